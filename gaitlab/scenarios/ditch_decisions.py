"""Footstep decisions for the paper's ditch scenario across push strengths (Section V-C, Fig. 7).

A model-level table, no simulation: the robot steps in place in front of the ditch, on its right
foot, with the left foot due to land beside it; a push of F newtons for `push_duration_s` on a
robot of mass M changes the COM velocity by the impulse F dt / M, which moves the CP by that
velocity over omega (Eq. 8). The step modification
of Section V then decides landing point, step time and COG torque, strategy by strategy.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from gaitlab import terrain
from gaitlab.core import footstep, lipm, paper, polygon
from gaitlab.errors import GaitlabError
from gaitlab.humanoid import robot
from gaitlab.sim import limits
from gaitlab.terrain import regions


@dataclasses.dataclass(frozen=True)
class DitchScenario:
    """Parameters of the ditch table (defaults: the paper's simulation, JAXON's mass)."""

    gap_width_m: float = paper.PAPER_DITCH_WIDTH_M
    push_duration_s: float = 0.1
    mass_kg: float = paper.JAXON_MASS_KG
    com_height_m: float = 1.0
    time_to_liftoff_s: float = 0.35  # remaining single support when the push ends
    t_min_s: float = 0.2  # authors' code: minimum remaining time
    t_max_s: float = 2.0  # authors' code: maximum step time
    foot_spacing_m: float = robot.NOMINAL_FOOT_SPACING_M
    reach_x_max_m: float = 0.7  # reachable rectangle, forward limit (Fig. 4)

    def __post_init__(self):
        """GaitlabError naming the field unless every field is positive, finite and fits
        float32 (the decision runs in float32), the gap is within gaitlab.sim.limits' bound,
        and t_min_s <= time_to_liftoff_s <= t_max_s is possible."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and 0 < value <= limits.FLOAT32_MAX):
                raise GaitlabError(
                    f"{f.name}: must be a positive finite number that fits float32, got {value}"
                )
        if self.gap_width_m > limits.MAX_GAP_WIDTH_M:
            raise GaitlabError(
                f"gap_width_m: must be <= {limits.MAX_GAP_WIDTH_M:g} m, got {self.gap_width_m:g}"
            )
        if self.t_min_s > self.t_max_s:
            raise GaitlabError(f"t_min_s: {self.t_min_s} exceeds t_max_s {self.t_max_s}")
        if self.time_to_liftoff_s > self.t_max_s:
            raise GaitlabError(
                f"time_to_liftoff_s: must be <= t_max_s ({self.t_max_s:g} s, the "
                f"longest step time), got {self.time_to_liftoff_s:g}"
            )


def check_forces(forces_n) -> np.ndarray:
    """forces_n as a (F,) float64 array [N]; GaitlabError unless it holds at least one force,
    each finite, >= 0 and within gaitlab.sim.limits' bound (that of a sweep spec)."""
    forces = np.asarray(forces_n, dtype=np.float64)
    if (
        forces.ndim != 1
        or forces.size == 0
        or not np.all(np.isfinite(forces))
        or np.any(forces < 0)
        or np.any(forces > limits.MAX_PUSH_FORCE_N)
    ):
        raise GaitlabError(
            f"forces_n: need at least one force, each finite, >= 0 and <= "
            f"{limits.MAX_PUSH_FORCE_N:g} N, got {forces_n}"
        )
    return forces


def decision_table(forces_n, scenario: DitchScenario = DitchScenario(), strategies=None):
    """One row per (force, strategy): a list of dicts with the decision's fields."""
    strategies = list(footstep.STRATEGY_NAMES) if strategies is None else list(strategies)
    codes = [int(footstep.strategy_from_name(s)) for s in strategies]
    forces = check_forces(forces_n)

    layout = terrain.ditch(scenario.gap_width_m, k_stones=2)
    region_set = regions.region_set(layout, m_max=4, n_max=8, sole_half_m=robot.SOLE_HALF_M)
    half = scenario.foot_spacing_m / 2
    support_xy = jnp.asarray([0.0, -half], jnp.float32)  # right foot supports
    reach = regions.ReachableRect(x_max_m=scenario.reach_x_max_m)
    reachable = regions.reachable_regions(region_set, support_xy, 0.0, True, reach)
    sole = robot.SOLE_CORNERS_M + np.asarray(support_xy)
    support = polygon.from_points(sole, 4)
    params = footstep.step_params(mass_kg=scenario.mass_kg)
    w = lipm.omega(scenario.com_height_m)

    # Before the push the CP is where steady stepping in place has it: Eq. 14 backwards from
    # the next foot at lift-off, with the ZMP at the sole centre. The push adds dv / omega.
    zmp = np.asarray(support_xy) + robot.SOLE_CENTER_M
    landing = np.array([0.0, half])
    cp0 = zmp + (landing - zmp) * np.exp(-float(w) * scenario.time_to_liftoff_s)
    impulse = forces * scenario.push_duration_s
    cp_x = cp0[0] + impulse / scenario.mass_kg / float(w)  # Eq. 8 with a velocity kick
    f32 = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
    states = footstep.StepState(
        cp_m=f32(np.stack([cp_x, np.full_like(cp_x, cp0[1])], axis=1)),
        omega_per_s=f32(np.full_like(cp_x, w)),
        foot_pos_m=f32(np.tile(np.asarray(support_xy), (len(cp_x), 1))),
        foot_yaw_rad=f32(np.zeros_like(cp_x)),
        nominal_landing_m=f32(np.tile(landing, (len(cp_x), 1))),
        time_to_liftoff_s=f32(np.full_like(cp_x, scenario.time_to_liftoff_s)),
        t_min_s=f32(np.full_like(cp_x, scenario.t_min_s)),
        t_max_s=f32(np.full_like(cp_x, scenario.t_max_s)),
    )
    decide = jax.jit(jax.vmap(footstep.decide_footstep, in_axes=(None, 0, None, None, None)))
    rows = []
    for name, code in zip(strategies, codes):
        d = jax.device_get(decide(jnp.int32(code), states, support, reachable, params))
        for i, force in enumerate(forces):
            rows.append(
                dict(
                    push_force_n=float(force),
                    impulse_ns=float(impulse[i]),
                    cp_x_m=float(cp_x[i]),
                    strategy=name,
                    landing_x_m=float(d.landing_m[i, 0]),
                    landing_y_m=float(d.landing_m[i, 1]),
                    time_to_liftoff_s=float(d.time_to_liftoff_s[i]),
                    cog_torque_y_nm=float(d.cog_torque_nm[i, 1]),
                    case=footstep.CASE_LABELS[int(d.case[i])],
                    region=int(d.region[i]),
                    in_region=bool(_in_any(region_set, d.landing_m[i])),
                    status=int(d.status[i]),
                )
            )
    return rows


def _in_any(region_set: polygon.Polygon, point) -> bool:
    inside = jax.vmap(polygon.contains, in_axes=(0, None))(region_set, jnp.asarray(point))
    return bool(np.any(np.asarray(inside)))


def format_table(rows, scenario: DitchScenario) -> str:
    """A plain-text table of `decision_table` rows, one block per strategy."""
    head = (
        f"Ditch {scenario.gap_width_m:.2f} m wide from x = {terrain.EDGE_X_M:.2f} m; "
        f"push {scenario.push_duration_s:.2f} s on a {scenario.mass_kg:.0f} kg robot, "
        f"COM height {scenario.com_height_m:.2f} m, T_d = {scenario.time_to_liftoff_s:.2f} s"
    )
    cols = (
        "push_force_n",
        "impulse_ns",
        "cp_x_m",
        "strategy",
        "landing_x_m",
        "landing_y_m",
        "time_to_liftoff_s",
        "cog_torque_y_nm",
        "case",
        "in_region",
    )
    titles = (
        "force N",
        "impulse Ns",
        "CP x m",
        "strategy",
        "land x m",
        "land y m",
        "T_d s",
        "torque y Nm",
        "Fig.5",
        "on ground",
    )
    widths = [max(len(t), 15 if c == "strategy" else 9) for c, t in zip(cols, titles)]
    fmt = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = [head, "  ".join(t.rjust(w) for t, w in zip(titles, widths))]
    last = None
    for r in rows:
        if last is not None and r["strategy"] != last:
            lines.append("")
        last = r["strategy"]
        lines.append("  ".join(fmt(r[c]).rjust(w) for c, w in zip(cols, widths)))
    return "\n".join(lines)
