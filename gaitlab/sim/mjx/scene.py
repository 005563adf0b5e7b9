"""The MJX scene: the humanoid with a pit floor and a parked pool of stones (MjxConfig, the
compiled MuJoCo model, its contact and solver caps), and the ids the rollout reads."""

import dataclasses
import functools

import mujoco

from gaitlab.humanoid import gait, robot
from gaitlab.sim.mjx import stones
from gaitlab.terrain import Layout

# MJX contact caps (stones.scene_spec): 8 sole spheres, each touching at most two geoms.
CONTACT_CAP = 16
SOLVER_ITERATIONS, LS_ITERATIONS = 4, 8  # the humanoid's MJCF's Newton settings


@dataclasses.dataclass(frozen=True)
class MjxConfig:
    """Static parameters of the MJX rollouts (host side).

    k_stones: stone pool size (one compiled model per K). m_max, n_max: region set size.
    episode_s: rollout length. step_length_m, num_steps: the walking command (0 m: in place).
    stand: stand still; the robot steps only while its CP asks for it (module docstring).
    max_contact_points, max_geom_pairs: MJX's contact caps (-1: none; stones.scene_spec).
    solver_iterations, ls_iterations: the Newton solver's caps (MuJoCo's defaults: 100, 50).
    """

    k_stones: int = 16
    m_max: int = 8
    n_max: int = 8
    episode_s: float = 4.0
    stand: bool = False
    step_length_m: float = 0.0
    num_steps: int = 1_000_000
    max_contact_points: int = CONTACT_CAP
    max_geom_pairs: int = CONTACT_CAP
    solver_iterations: int = SOLVER_ITERATIONS
    ls_iterations: int = LS_ITERATIONS

    def __post_init__(self):
        if self.k_stones < 1 or self.m_max < 1 or self.n_max < 3:
            raise ValueError(
                f"k_stones, m_max, n_max: need >= 1, >= 1, >= 3; got "
                f"{self.k_stones}, {self.m_max}, {self.n_max}"
            )
        if not self.episode_s > 0:
            raise ValueError(f"episode_s: must be > 0, got {self.episode_s}")
        if self.solver_iterations < 1 or self.ls_iterations < 1:
            raise ValueError(
                f"solver_iterations, ls_iterations: need >= 1; got "
                f"{self.solver_iterations}, {self.ls_iterations}"
            )

    def model(self) -> mujoco.MjModel:
        """The scene of this configuration (stone pool, contact caps, solver), MuJoCo C."""
        return scene_model(
            self.k_stones,
            self.max_contact_points,
            self.max_geom_pairs,
            self.solver_iterations,
            self.ls_iterations,
        )

    @property
    def n_ticks(self) -> int:
        return int(round(self.episode_s / robot.TIMESTEP_S))

    def command(self, step_plan_m=None) -> gait.Command:
        """The walking command at the start (a standing robot: stepping, but no steps left);
        step_plan_m: a rollout's own step lengths (P,) [m] in place of step_length_m."""
        if self.stand:
            return gait.Command.make(gait.MODE_STEP, 0.0, 0)
        lengths = self.step_length_m if step_plan_m is None else step_plan_m
        return gait.Command.make(gait.MODE_STEP, lengths, self.num_steps)


@functools.lru_cache(maxsize=4)
def scene_model(
    k_stones: int,
    max_contact_points: int = CONTACT_CAP,
    max_geom_pairs: int = CONTACT_CAP,
    solver_iterations: int = SOLVER_ITERATIONS,
    ls_iterations: int = LS_ITERATIONS,
) -> mujoco.MjModel:
    """The humanoid with a pit floor and a parked pool of k_stones stones (MuJoCo C model),
    with MJX's contact caps and the Newton solver's iteration caps."""
    feet = [g for side in robot.SOLE_CONTACT_GEOMS for g in side]
    spec = stones.scene_spec(
        robot.MJCF_PATH,
        k_stones=k_stones,
        foot_geoms=feet,
        max_contact_points=max_contact_points,
        max_geom_pairs=max_geom_pairs,
    )
    spec.option.iterations, spec.option.ls_iterations = solver_iterations, ls_iterations
    return spec.compile()


@dataclasses.dataclass(frozen=True)
class Ids:
    torso: int
    feet: tuple
    non_foot_bodies: tuple
    ankle_sites: tuple
    sole_geoms: tuple


@functools.lru_cache(maxsize=4)
def ids(k_stones: int) -> Ids:
    m, _ = kinematics(k_stones)
    body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    feet = tuple(body(n) for n in robot.FOOT_BODIES)
    non_foot = tuple(i for i in range(1, m.nbody) if i not in feet)
    return Ids(
        torso=body(robot.TORSO_BODY),
        feet=feet,
        non_foot_bodies=non_foot,
        ankle_sites=tuple(
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in robot.ANKLE_SITES
        ),
        sole_geoms=tuple(
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)
            for side in robot.SOLE_CONTACT_GEOMS
            for g in side
        ),
    )


@functools.lru_cache(maxsize=4)
def kinematics(k_stones: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene's MuJoCo C model (host-side name lookups and kinematics; never modified) and
    a scratch MjData for settle_height (one thread: the sweep's host set-up)."""
    m = scene_model(k_stones)
    return m, mujoco.MjData(m)


HEADLIGHT_AMBIENT = 0.35


def layout_model(layout: Layout) -> mujoco.MjModel:
    """The humanoid on the layout's stones and the pit floor (MuJoCo C model)."""
    feet = [g for side in robot.SOLE_CONTACT_GEOMS for g in side]
    model = stones.scene_spec(
        robot.MJCF_PATH, k_stones=layout.k_stones, foot_geoms=feet, layout=layout
    ).compile()
    model.vis.headlight.ambient[:] = HEADLIGHT_AMBIENT
    return model
