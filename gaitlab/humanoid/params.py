"""The controller's parameters (ControllerParams) and the named presets the results use.

The defaults are the configuration of the published force-gap maps; each other configuration a
result uses is a named preset of overrides (PRESETS), shared by the scenarios
(`gaitlab.scenarios`) and the sweep specs (`[controller] preset = "..."`).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
from flax import struct

from gaitlab.core import footstep
from gaitlab.errors import GaitlabError
from gaitlab.humanoid import arm_drive, gait, robot
from gaitlab.terrain import regions


@struct.dataclass
class ControllerParams:
    """Parameters of the controller (pytree of scalars, so sweeps may vary them).

    gait, arm: see gait.GaitParams, arm_drive.ArmParams.
    step: footstep.StepParams of the step modification.
    reach: regions.ReachableRect, where the swing foot can land relative to the support foot.
    strategy: footstep.Strategy as int32 (traced, so one compiled tick serves all strategies).
    com_height_m: COM height above the sole plane used in Eq. 2 [m].
    pelvis_height_m: pelvis origin above the support sole plane [m].
    zmp_feedback_gain_per_s: COM-compliance gain, d(offset)/dt = k (zmp_meas - zmp_des) [1/s].
    zmp_feedback_leak_per_s: leak of that offset [1/s].
    zmp_feedback_limit_m: bound of that offset [m].
    min_horizon_s: lower bound on T_d in Eq. 10 [s]. Eq. 10's CP gain 2 / (1 - e^{-2 w T_d})
      grows without bound as the double support ends (T_d -> 0); bounding T_d keeps the ZMP from
      jumping between the polygon's edges at every lift-off.
    sync_pos_per_s, sync_vel_per_s: rates at which the COM reference position and velocity are
      pulled towards the measured ones [1/s].
    min_step_time_s: least time from the swing foot's lift-off to the support foot's lift-off.
    max_step_time_s: the same, largest.
    min_remaining_s: below this remaining swing time the step decision is frozen [s].
    ground_filter_s: time constant of the pelvis height following the support height [s].
    liftoff_hold_max_s: longest extension of a double support while the CP has not reached the
      next support foot (liftoff_hold.hold_liftoff, Eq. 7) [s]; 0 disables it.
    swing_speed_max_mps: mean horizontal speed the swing foot can still make: the step time of
      a landing d metres from the swing foot is at least d / this (footstep.StepState's reach
      limit) [m/s]; 0 disables it.
    landing_tail_s: the swing foot's horizontal motion ends this long before its landing, so it
      comes down vertically onto the target (gait.swing_update); the reach limit adds it, and the
      decision is frozen at least this long before the landing (decision_open), so the target
      does not move once the foot has arrived above it [s].
    swing_pelvis_feedback: how much (0-1) of the measured pelvis pose the swing leg's IK uses in
      place of the reference pose (the COM's pelvis position, upright): its position and its
      roll and pitch, not its yaw; the stance leg's IK keeps the reference. At 1 the swing foot
      follows its world reference however the body leans after a push.
    pelvis_reach_margin_m: reach-aware pelvis height (pelvis_drop); 0 (the default) disables
      it. When > 0, in double support the commanded pelvis is lowered below pelvis_height_m
      (at most pelvis_drop_max_m, at pelvis_drop_rate_mps) so that the rear foot, the one to
      lift off next, stays within thigh + shank - this margin of its hip; and the LIPM's omega
      (Eq. 2) wherever the tick uses it (CP, step decision, Eq. 10 ZMP, COM reference, and so
      the lift-off hold) is that of the COM height commanded, com_height_m - the lowering [m].
    pelvis_drop_max_m: the largest such lowering [m].
    pelvis_drop_rate_mps: the speed at which the lowering follows what the reach needs, down
      and back up [m/s].
    arm_momentum_drive: how the body realizes the COG torque of Eq. 35 (arm_drive.arm_step), an
      arm_drive.ArmDrive (static: one compiled tick per drive): ARMS, joint accelerations
      solved from the arms' centroidal momentum matrix at the current arm reference, rotated
      into the world with the measured pelvis orientation, within the arm actuators' force
      limits and the joint ranges (the paper's "whole-body IK with constraints on angular
      momentum", Sec. V-A(2)); ARMS_WAIST, the same solve over the arms and the waist pitch
      (arm_drive.torso_momentum_matrix), the waist_p target then following the drive's waist
      reference (otherwise it is 0, upright, as is waist_y always).  The waist pitch moves
      the whole-body COM (hip strategy); the COM tracking keeps it: the pelvis is placed at
      com_cmd + (measured pelvis - measured COM), the COM read from the sensors (estimate.py:
      subtreecom of the root), so the legs shift the pelvis against the torso's COM shift one
      tick later.  `make` bounds the decision's torque (step.torque_max_nm) by what the drive
      can deliver (arm_drive.DELIVERABLE) unless `step` is given.
    torque_impulse_bound: the share of the drive's one-swing impulse at the decided swing's
      duration (arm_drive.DELIVERABLE.impulse_nms, per axis and sign) that the decisions of
      one swing may command in all: each tick the torque bound becomes min(torque_max_nm,
      (share x impulse - the impulse this swing already commanded) / the decided swing's
      remaining time)
      (controller.impulse_bounded_step; static; 0 = only torque_max_nm). 1 by default, so
      that a deficiency beyond what the arms and waist can make shows up as a longer step or
      a fall rather than as a torque the body never produces.
    region_distance_weight, region_cosine: footstep.StepParams.distance_weight and
      .region_cosine, which `make` puts into `step` (unless `step` is given): 0, Eq. 36 as the
      paper writes it, by default.
    """

    gait: gait.GaitParams
    arm: arm_drive.ArmParams
    step: footstep.StepParams
    strategy: jnp.ndarray
    reach: regions.ReachableRect = regions.ReachableRect()
    com_height_m: float = 0.98
    pelvis_height_m: float = robot.NOMINAL_PELVIS_HEIGHT_M
    zmp_feedback_gain_per_s: float = 15.0
    zmp_feedback_leak_per_s: float = 2.0
    zmp_feedback_limit_m: float = 0.05
    min_horizon_s: float = 0.3
    sync_pos_per_s: float = 2.0
    sync_vel_per_s: float = 2.0
    min_step_time_s: float = 0.5
    max_step_time_s: float = 2.0
    min_remaining_s: float = 0.2
    ground_filter_s: float = 0.2
    liftoff_hold_max_s: float = 1.0
    swing_speed_max_mps: float = 1.5
    landing_tail_s: float = 0.08
    swing_pelvis_feedback: float = 1.0
    pelvis_reach_margin_m: float = 0.0
    pelvis_drop_max_m: float = 0.1
    pelvis_drop_rate_mps: float = 0.1
    region_distance_weight: float = 0.0
    region_cosine: float = 0.0
    arm_momentum_drive: arm_drive.ArmDrive = struct.field(
        pytree_node=False, default=arm_drive.ArmDrive.ARMS_WAIST
    )
    torque_impulse_bound: float = struct.field(pytree_node=False, default=1.0)

    @classmethod
    def make(
        cls, strategy: str = "full", dtype=jnp.float32, preset: str = "map", **overrides
    ) -> ControllerParams:
        """The parameters of a named preset (PRESETS) with a named strategy
        (footstep.STRATEGY_NAMES), then `overrides` (field=value; `gait` a GaitParams).

        Raises GaitlabError, naming the field, for an unknown preset or parameters that do not
        fit together (check).
        """
        fields = preset_fields(preset)
        gait_fields = fields.pop("gait", {})
        crouch_m = fields.pop("crouch_m", 0.0)
        if crouch_m:
            fields.update(
                pelvis_height_m=cls.pelvis_height_m - crouch_m,
                com_height_m=cls.com_height_m - crouch_m,
            )
        fields.update(overrides)
        drive = arm_drive_from(fields.pop("arm_momentum_drive", cls.arm_momentum_drive))
        return cls(
            gait=fields.pop("gait", gait.GaitParams(**gait_fields)),
            arm=fields.pop("arm", arm_drive.ArmParams()),
            step=fields.pop(
                "step",
                footstep.step_params(
                    mass_kg=robot.MASS_KG,
                    torque_max_nm=arm_drive.DELIVERABLE[drive].torque_nm,
                    distance_weight=fields.get(
                        "region_distance_weight", cls.region_distance_weight
                    ),
                    region_cosine=fields.get("region_cosine", cls.region_cosine),
                    dtype=dtype,
                ),
            ),
            arm_momentum_drive=drive,
            strategy=jnp.int32(footstep.strategy_from_name(strategy)),
            **fields,
        ).check()

    def check(self) -> ControllerParams:
        """self, after checking (on concrete values) that the step times fit together: the
        shortest swing, min_step_time_s - gait.double_support_s, must be > 0, max_step_time_s
        >= min_step_time_s, swing_pelvis_feedback in [0, 1], pelvis_reach_margin_m,
        pelvis_drop_max_m and torque_impulse_bound >= 0, pelvis_drop_rate_mps > 0,
        arm_momentum_drive an ArmDrive, and landing_tail_s shorter than the shortest swing
        (else the foot would reach its target's x-y at lift-off). ValueError naming the field
        otherwise."""
        ds_s = float(self.gait.double_support_s)
        min_s, max_s = float(self.min_step_time_s), float(self.max_step_time_s)
        if min_s <= ds_s:
            raise ValueError(
                f"min_step_time_s: must be > gait.double_support_s = {ds_s:g} s "
                f"(the step time includes the double support), got {min_s:g}"
            )
        if max_s < min_s:
            raise ValueError(
                f"max_step_time_s: must be >= min_step_time_s = {min_s:g} s, got {max_s:g}"
            )
        if not 0.0 <= float(self.swing_pelvis_feedback) <= 1.0:
            raise ValueError(
                f"swing_pelvis_feedback: must be in [0, 1], got "
                f"{float(self.swing_pelvis_feedback):g}"
            )
        for name in ("pelvis_reach_margin_m", "pelvis_drop_max_m", "torque_impulse_bound"):
            if not float(getattr(self, name)) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {float(getattr(self, name)):g}")
        if not float(self.pelvis_drop_rate_mps) > 0.0:
            raise ValueError(
                f"pelvis_drop_rate_mps: must be > 0, got {float(self.pelvis_drop_rate_mps):g}"
            )
        if not isinstance(self.arm_momentum_drive, arm_drive.ArmDrive):
            arm_drive_from(self.arm_momentum_drive)  # names what is allowed
            raise GaitlabError(
                "arm_momentum_drive: must be an arm_drive.ArmDrive, got "
                f"{self.arm_momentum_drive!r}"
            )
        if float(self.landing_tail_s) >= min_s - ds_s:
            raise ValueError(
                f"landing_tail_s: must be < the shortest swing, min_step_time_s - "
                f"gait.double_support_s = {min_s - ds_s:g} s, got "
                f"{float(self.landing_tail_s):g}"
            )
        return self


# The controller without the additions that carry the map across the ditch (no lift-off hold,
# no swing-speed limit on the step time, no vertical landing tail, the swing leg placed from the
# reference pelvis): the configuration of the flat-floor walks and the stepping-stone scenarios.
_PLAIN = dict(
    liftoff_hold_max_s=0.0, swing_speed_max_mps=0.0, landing_tail_s=0.0, swing_pelvis_feedback=0.0
)

# Named configurations: overrides of ControllerParams' defaults. `gait` holds GaitParams fields;
# `crouch_m` lowers the pelvis and the COM height together [m].
PRESETS: dict[str, dict] = {
    "map": {},  # the defaults: the force-gap maps
    "paper-ditch": dict(swing_pelvis_feedback=0.0),  # `gaitlab run paper-ditch`
    "plain": _PLAIN,  # flat floor, stones-push
    # stones-path: a slower cycle for 0.58 m crossings from rest, a 5 cm crouch for reach, and a
    # softer COM compliance, which rocked the robot between feet 0.58 m apart at 15/s.
    "stones-path": dict(
        _PLAIN,
        gait=dict(single_support_s=0.8, double_support_s=0.3),
        crouch_m=0.05,
        zmp_feedback_gain_per_s=5.0,
    ),
}

# The scalar fields a [controller] table or a preset may set.
SCALAR_FIELDS = tuple(
    f.name
    for f in dataclasses.fields(ControllerParams)
    if f.name not in ("gait", "arm", "step", "strategy", "reach")
)


def arm_drive_from(value) -> arm_drive.ArmDrive:
    """The ArmDrive for an ArmDrive, its name (case-insensitive) or its number (a spec's
    [controller] arm_momentum_drive); GaitlabError naming the field and the drives otherwise."""
    drives = ", ".join(f"{d.value} ({d.name.lower()})" for d in arm_drive.ArmDrive)
    if isinstance(value, arm_drive.ArmDrive):
        return value
    try:
        if isinstance(value, str):
            return arm_drive.ArmDrive[value.upper()]
        if float(value) == int(value):
            return arm_drive.ArmDrive(int(value))
    except (KeyError, ValueError, TypeError, OverflowError):
        pass
    raise GaitlabError(f"arm_momentum_drive: must be one of {drives}, got {value!r}")


def preset_fields(name: str) -> dict:
    """A copy of the overrides of preset `name`; GaitlabError listing the presets otherwise."""
    if name not in PRESETS:
        raise GaitlabError(f"preset: unknown {name!r}; expected one of {', '.join(PRESETS)}")
    fields = dict(PRESETS[name])
    if "gait" in fields:
        fields["gait"] = dict(fields["gait"])
    return fields
