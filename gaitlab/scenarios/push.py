"""Push-recovery scenarios on sparse footholds (Kojio et al. Sec. V-C, VII-C), one robot or a
small batch at a time in MJX:

    paper-ditch   stepping in place (0.7 s cycle) in front of a 0.35 m ditch, pushed forward on
                  the torso: the paper's 400 N for 0.1 s on JAXON (127 kg), scaled by mass to
                  this robot (PAPER_PUSH_FORCE_N; Figs. 7, 8).
    stones-push   standing still on the start stone of a stepping-stone path, pushed from
                  behind; it steps only while its capture point asks for it (Figs. 14, 15).
    stones-path   walking forward on a regular path of stones with 0.25 m gaps, no push, on a
                  nominal footstep plan on the stones (path_step_plan).

Each names its controller preset (gaitlab.humanoid.params.PRESETS)."""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitlab import terrain
from gaitlab.core import paper
from gaitlab.humanoid import gait, robot
from gaitlab.humanoid.params import ControllerParams, preset_fields
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.terrain import regions

PAPER_PUSH_FORCE_N = paper.scaled_push_force_n(robot.MASS_KG)  # the paper's push, scaled by mass


# The stepping-stone path of stones-push and stones-path: stones wide enough for both feet side
# by side and long enough for both feet one behind the other (their regions, eroded by the sole
# and shrunk by 3 cm, are 0.18 m long). Any step across a gap is at least gap + sole length +
# 2 x 3 cm (0.52 m for 0.25 m gaps) from sole centre to sole centre.
PATH_STONE_LENGTH_M = 0.45
PATH_STONE_WIDTH_M = 0.6
PATH_STONES = 4
PATH_GAP_M = 0.25
# The plan's landing points lie this far inside a region's back and front edges along x. At the
# landing tick (where the rollout counts landings in a region) the foot was 2-3 cm short of its
# reference after the 0.7 m swing of this path (two seeds), so the plan keeps more room behind
# a landing than in front.
PATH_BACK_MARGIN_M = 0.045
PATH_FRONT_MARGIN_M = 0.015


def path_layout(gap_width_m: float = PATH_GAP_M, k_stones: int = PATH_STONES + 1):
    """The stepping-stone path of stones-push and stones-path: start platform, PATH_STONES
    level stones PATH_STONE_LENGTH_M x PATH_STONE_WIDTH_M, gaps gap_width_m, in a straight line."""
    return terrain.stone_path(
        gap_width_m,
        k_stones=k_stones,
        n_stones=PATH_STONES,
        stone_length_m=PATH_STONE_LENGTH_M,
        stone_width_m=PATH_STONE_WIDTH_M,
        lateral_stagger_m=0.0,
    )


def path_step_plan(
    layout: terrain.Layout,
    back_margin_m: float = PATH_BACK_MARGIN_M,
    front_margin_m: float = PATH_FRONT_MARGIN_M,
    start_sole_x_m: float = float(robot.SOLE_CENTER_M[0]),
) -> tuple:
    """Nominal step lengths [m] (gait.Command.step_length_m) that put every nominal footstep
    on a stone of a straight path, both feet on each stone, and a closing step on the last.

    The steppable regions (Sec. IV-A: footholds shrunk by the authors' 0.03 m and eroded by the
    sole rectangle, so a sole centre inside keeps the whole sole on the stone) are ordered
    along x. The first (right) step goes front_margin_m inside the front edge of the start
    platform's region; then on each stone the left foot lands back_margin_m inside the
    region's back edge and the right foot front_margin_m inside its front edge. A gap of
    width g is thus crossed by a step of g + sole length + 2 x shrink + both margins (0.58 m
    for g = 0.25 m and the defaults), the step on a stone is the region's length less both
    margins. The footstep decision (Sec. V) still modifies every step from the measured CP.
    start_sole_x_m: sole centre x of both feet at the start (ankles at x = 0).
    """
    rs = regions.region_set(layout, m_max=layout.k_stones, n_max=8, sole_half_m=robot.SOLE_HALF_M)
    spans = sorted(
        (float(v[:c, 0].min()), float(v[:c, 0].max()))
        for v, c in zip(np.asarray(rs.vertices_m), np.asarray(rs.count))
        if c > 0
    )
    targets = [spans[0][1] - front_margin_m]
    for lo, hi in spans[1:]:
        if hi - lo < back_margin_m + front_margin_m:
            raise ValueError(
                f"back_margin_m, front_margin_m: a region {hi - lo:.3f} m long "
                f"leaves no room for two footsteps {back_margin_m} m and "
                f"{front_margin_m} m inside its edges"
            )
        targets += [lo + back_margin_m, hi - front_margin_m]
    xs = [start_sole_x_m, *targets]
    return tuple(round(b - a, 6) for a, b in zip(xs[:-1], xs[1:]))


@dataclasses.dataclass(frozen=True)
class PushScenario:
    """A named push scenario: terrain, walking command, episode, default push and controller.

    kind: terrain layout kind ("ditch" or "path"); gap_width_m its default gap [m].
    cfg: MjxConfig (pool size, episode, command).
    push_*: defaults of the push (force [N], duration [s], direction [rad], 0 = +x = from behind,
      onset [s]).
    preset: the controller's preset (gaitlab.humanoid.params.PRESETS).
    initial_shift_s: the double support before the first lift-off [s] (None: the preset's).
    still_s: time of the video's still [s] (None: a fixed delay after the push onset).
    """

    name: str
    description: str
    kind: str
    gap_width_m: float
    cfg: MjxConfig
    push_force_n: float
    push_duration_s: float
    push_direction_rad: float
    push_onset_s: float
    preset: str = "plain"
    initial_shift_s: float | None = None
    still_s: float | None = None

    def layout(self, gap_width_m: float | None = None) -> terrain.Layout:
        gap = self.gap_width_m if gap_width_m is None else gap_width_m
        if self.kind == "ditch":
            return terrain.ditch(gap, k_stones=self.cfg.k_stones)
        return path_layout(gap, self.cfg.k_stones)

    @property
    def crouch_m(self) -> float:
        """How far the preset lowers the pelvis and COM below their defaults [m]."""
        return preset_fields(self.preset).get("crouch_m", 0.0)

    def params(self, strategy: str) -> ControllerParams:
        """The controller of this scenario with a named strategy."""
        gait_fields = preset_fields(self.preset).get("gait", {})
        if self.initial_shift_s is not None:
            gait_fields["initial_shift_s"] = self.initial_shift_s
        return ControllerParams.make(
            strategy, preset=self.preset, gait=gait.GaitParams(**gait_fields)
        )


# stones-path: the plan's steps (one onto the platform front, two per stone), then a closing
# step beside the last one, 2 s of standing after, at its preset's slower step cycle.
_PATH_PLAN = path_step_plan(path_layout())
_PATH_WALK_STEPS = len(_PATH_PLAN) + 1
_PATH_GAIT = gait.GaitParams(**preset_fields("stones-path")["gait"])
_PATH_CYCLE_S = _PATH_GAIT.single_support_s + _PATH_GAIT.double_support_s
SCENARIOS = {
    s.name: s
    for s in [
        PushScenario(
            "paper-ditch",
            "step in place before a ditch (paper: 0.35 m), pushed forward (Sec. V-C)",
            "ditch",
            paper.PAPER_DITCH_WIDTH_M,
            MjxConfig(k_stones=2, m_max=4, episode_s=5.0),
            PAPER_PUSH_FORCE_N,
            paper.PAPER_PUSH_DURATION_S,
            0.0,
            1.2,
            preset="paper-ditch",
        ),
        PushScenario(
            "stones-push",
            "stand on stepping stones, pushed from behind (Sec. VII-C)",
            "path",
            PATH_GAP_M,
            MjxConfig(k_stones=PATH_STONES + 1, m_max=PATH_STONES + 1, episode_s=5.0, stand=True),
            PAPER_PUSH_FORCE_N,
            paper.PAPER_PUSH_DURATION_S,
            0.0,
            0.5,
            preset="plain",
            initial_shift_s=0.1,
        ),
        PushScenario(
            "stones-path",
            "walk forward on stones with 0.25 m gaps",
            "path",
            PATH_GAP_M,
            MjxConfig(
                k_stones=PATH_STONES + 1,
                m_max=PATH_STONES + 1,
                episode_s=0.5 + _PATH_CYCLE_S * _PATH_WALK_STEPS + 2.0,
                step_length_m=_PATH_PLAN,
                num_steps=_PATH_WALK_STEPS,
            ),
            0.0,
            paper.PAPER_PUSH_DURATION_S,
            0.0,
            1.0,
            preset="stones-path",
            # halfway through the swing across the second gap
            still_s=0.5 + 3 * _PATH_CYCLE_S + 0.5 * _PATH_GAIT.single_support_s,
        ),
    ]
}


def get(name: str) -> PushScenario:
    """Push scenario by name; ValueError listing the valid names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"scenario: unknown {name!r}; expected one of {', '.join(SCENARIOS)}"
        ) from None
