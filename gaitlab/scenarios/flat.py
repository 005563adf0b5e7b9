"""Flat-floor scenarios for one robot: `stand` (10 s), `step-in-place` (30 s) and `walk-flat`
(20 steps of 0.15 m, a closing step, then standing), with their command and final outcome."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import mujoco

from gaitlab.humanoid import gait, robot
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import outcomes


@dataclasses.dataclass(frozen=True)
class Scenario:
    """name, duration_s, command (gait.Command fields) and a one-line description."""

    name: str
    duration_s: float
    mode: int
    step_length_m: float
    num_steps: int
    description: str

    def command(self, dtype=jnp.float32) -> gait.Command:
        return gait.Command.make(self.mode, self.step_length_m, self.num_steps, dtype=dtype)


_WALK_STEPS = 20
SCENARIOS = {
    s.name: s
    for s in [
        Scenario("stand", 10.0, gait.MODE_STAND, 0.0, 0, "stand still for 10 s"),
        Scenario("step-in-place", 30.0, gait.MODE_STEP, 0.0, 1_000_000, "step in place for 30 s"),
        Scenario(
            "walk-flat",
            0.5 + 0.7 * (_WALK_STEPS + 1) + 3.0,
            gait.MODE_STEP,
            0.15,
            _WALK_STEPS + 1,
            "20 steps of 0.15 m, a closing step, then stand",
        ),
    ]
}


def get(name: str) -> Scenario:
    """Scenario by name; ValueError listing the valid names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"scenario: unknown {name!r}; expected one of {', '.join(SCENARIOS)}"
        ) from None


def flat_model() -> mujoco.MjModel:
    """The humanoid on an infinite floor plane (contype 0, conaffinity 1, friction 1)."""
    spec = mujoco.MjSpec.from_file(str(robot.MJCF_PATH))
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        contype=robot.GROUND_CONTYPE,
        conaffinity=robot.GROUND_CONAFFINITY,
        material="grid",
    )
    return spec.compile()


def default_params(strategy: str = "full") -> ControllerParams:
    """The flat-floor scenarios' controller: the "plain" preset with a named strategy."""
    return ControllerParams.make(strategy, preset="plain")


def final_outcome(latched: int, steps_done: int, scenario: Scenario) -> int:
    """Success only if upright throughout and, for a finite walk, every step was taken."""
    if latched != outcomes.SUCCESS:
        return latched
    if (
        scenario.mode == gait.MODE_STEP
        and scenario.num_steps < 1000
        and steps_done < scenario.num_steps
    ):
        return outcomes.INCOMPLETE
    return outcomes.SUCCESS
