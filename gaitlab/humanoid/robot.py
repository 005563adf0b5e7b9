"""Constants of the gaitlab humanoid (the humanoid's MJCF): names, ids, sole, nominal posture.

The MJCF is compiled once at import to resolve names to ids; everything below is a plain Python
int, tuple or NumPy array, safe to close over in jitted code.

Conventions: world frame z up, x forward (walking direction), y to the robot's left.
Leg joint order everywhere in gaitlab: hip yaw (z), hip roll (x), hip pitch (y), knee (y),
ankle pitch (y), ankle roll (x); side index 0 = left, 1 = right.
"""

from __future__ import annotations

import pathlib

import mujoco
import numpy as np

from gaitlab.core import paper

# Package data (the humanoid's MJCF in a checkout links to it), so an installed wheel finds it.
MJCF_PATH = pathlib.Path(__file__).resolve().parent / "assets" / "humanoid.xml"

# Bodies, sites, sensors --------------------------------------------------------------------
ROOT_BODY = "pelvis"
TORSO_BODY = "torso"
FOOT_BODIES = ("l_foot", "r_foot")
ANKLE_SITES = ("l_ankle", "r_ankle")
SOLE_SITES = ("l_sole", "r_sole")
PELVIS_SITE = "pelvis_site"
SIDE_SIGN = (1.0, -1.0)  # +y for the left side, -y for the right side
SOLE_CONTACT_GEOMS = (
    ("l_sole_fl", "l_sole_fr", "l_sole_bl", "l_sole_br"),
    ("r_sole_fl", "r_sole_fr", "r_sole_bl", "r_sole_br"),
)
# Collision bits: foot contact spheres have contype=1, conaffinity=0; whatever the robot should
# stand on (floor, stones) must have contype=0, conaffinity=1.
GROUND_CONTYPE = 0
GROUND_CONAFFINITY = 1

SENSOR_COM_POS = "com_pos"  # subtreecom of the root body [m], world frame
SENSOR_COM_VEL = "com_vel"  # subtreelinvel of the root body [m/s], world frame
SENSOR_COM_ANGMOM = "com_angmom"  # subtreeangmom about the COM [kg m^2/s], world frame
SENSOR_ANKLE_FORCE = ("l_ankle_force", "r_ankle_force")  # [N], ankle site frame (foot frame)
SENSOR_ANKLE_TORQUE = ("l_ankle_torque", "r_ankle_torque")  # [N m], ankle site frame
SENSOR_PELVIS_POS = "pelvis_pos"  # [m], world frame
SENSOR_PELVIS_QUAT = "pelvis_quat"  # (w, x, y, z), world from pelvis
SENSOR_ANKLE_POS = ("l_ankle_pos", "r_ankle_pos")  # [m], world frame
SENSOR_FOOT_QUAT = ("l_foot_quat", "r_foot_quat")  # (w, x, y, z), world from foot
SENSOR_PELVIS_GYRO = "pelvis_gyro"
# Encoders (jointpos, jointvel) of DRIVE_JOINTS, named "<joint>_q" and "<joint>_qd".

# Joints and actuators ----------------------------------------------------------------------
LEG_JOINTS = (
    ("l_hip_y", "l_hip_r", "l_hip_p", "l_knee", "l_ankle_p", "l_ankle_r"),
    ("r_hip_y", "r_hip_r", "r_hip_p", "r_knee", "r_ankle_p", "r_ankle_r"),
)
WAIST_JOINTS = ("waist_y", "waist_p")
ARM_JOINTS = (
    ("l_shoulder_p", "l_shoulder_r", "l_shoulder_y", "l_elbow"),
    ("r_shoulder_p", "r_shoulder_r", "r_shoulder_y", "r_elbow"),
)
# The joints an arm drive moves (humanoid.arm_drive): the arms, left then right, and the waist
# pitch; the controller reads their encoders to close the drive's momentum loop.
DRIVE_JOINTS = ARM_JOINTS[0] + ARM_JOINTS[1] + ("waist_p",)
# Actuators carry the names of their joints.
ACTUATOR_NAMES = LEG_JOINTS[0] + LEG_JOINTS[1] + WAIST_JOINTS + ARM_JOINTS[0] + ARM_JOINTS[1]

# Geometry of the leg [m] -------------------------------------------------------------------
THIGH_LENGTH_M = 0.42
SHANK_LENGTH_M = 0.42
ANKLE_HEIGHT_M = 0.10  # ankle point above the sole plane
HIP_OFFSET_M = np.array([[0.0, 0.09, -0.1], [0.0, -0.09, -0.1]])  # hip point in the pelvis frame
# Sole rectangle relative to the ankle, in the foot frame [m] (JAXON's sole).
SOLE_X_M, SOLE_Y_M = paper.SOLE_X_M, paper.SOLE_Y_M
SOLE_CORNERS_M = np.array(  # CCW seen from above
    [
        [SOLE_X_M[0], SOLE_Y_M[0]],
        [SOLE_X_M[1], SOLE_Y_M[0]],
        [SOLE_X_M[1], SOLE_Y_M[1]],
        [SOLE_X_M[0], SOLE_Y_M[1]],
    ]
)
SOLE_CENTER_M = np.array([0.5 * (SOLE_X_M[0] + SOLE_X_M[1]), 0.0])  # sole centre offset [m]
SOLE_HALF_M = paper.SOLE_HALF_M  # [m]
SOLE_CONTACT_RADIUS_M = 0.01

# Nominal posture ---------------------------------------------------------------------------
NOMINAL_PELVIS_HEIGHT_M = 0.95  # pelvis origin above the sole plane when standing
NOMINAL_FOOT_SPACING_M = 0.18  # lateral distance between the ankles when standing
# Arm posture when idle [rad], per side, ARM_JOINTS order.
NOMINAL_ARM_Q = np.array([[0.0, 0.15, 0.0, -0.4], [0.0, -0.15, 0.0, -0.4]])


def load_model() -> mujoco.MjModel:
    """Compile the humanoid's MJCF (robot only, no ground)."""
    return mujoco.MjModel.from_xml_path(str(MJCF_PATH))


def _resolve() -> dict:
    m = load_model()

    def jid(name: str) -> int:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if i < 0:
            raise KeyError(f"joint {name!r} not in {MJCF_PATH.name}")
        return i

    def aid(name: str) -> int:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if i < 0:
            raise KeyError(f"actuator {name!r} not in {MJCF_PATH.name}")
        return i

    def sensor_slice(name: str) -> tuple[int, int]:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if i < 0:
            raise KeyError(f"sensor {name!r} not in {MJCF_PATH.name}")
        return int(m.sensor_adr[i]), int(m.sensor_adr[i] + m.sensor_dim[i])

    def sensor_run(names: list[str]) -> tuple[int, int]:
        """(start, stop) of scalar sensors that lie one after another in sensordata."""
        slices = [sensor_slice(n) for n in names]
        if any(b[0] != a[1] for a, b in zip(slices, slices[1:])) or any(
            b - a != 1 for a, b in slices
        ):
            raise ValueError(f"sensors {names[0]}..{names[-1]} must be scalars, in order")
        return slices[0][0], slices[-1][1]

    if (
        tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu))
        != ACTUATOR_NAMES
    ):
        raise ValueError("actuator order in humanoid.xml differs from robot.ACTUATOR_NAMES")
    act_joint = np.array([m.actuator_trnid[aid(n), 0] for n in ACTUATOR_NAMES])
    return dict(
        nq=int(m.nq),
        nv=int(m.nv),
        nu=int(m.nu),
        nsensordata=int(m.nsensordata),
        mass_kg=float(
            m.body_subtreemass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ROOT_BODY)]
        ),
        root_body_id=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ROOT_BODY),
        act_qpos_adr=np.array([m.jnt_qposadr[j] for j in act_joint]),
        act_dof_adr=np.array([m.jnt_dofadr[j] for j in act_joint]),
        act_ctrl_range=np.array(m.actuator_ctrlrange),
        leg_qpos_adr=np.array([[m.jnt_qposadr[jid(n)] for n in side] for side in LEG_JOINTS]),
        leg_act_id=np.array([[aid(n) for n in side] for side in LEG_JOINTS]),
        arm_act_id=np.array([[aid(n) for n in side] for side in ARM_JOINTS]),
        waist_act_id=np.array([aid(n) for n in WAIST_JOINTS]),
        leg_range=np.array([[m.jnt_range[jid(n)] for n in side] for side in LEG_JOINTS]),
        arm_range=np.array([[m.jnt_range[jid(n)] for n in side] for side in ARM_JOINTS]),
        sensor=dict(
            com_pos=sensor_slice(SENSOR_COM_POS),
            com_vel=sensor_slice(SENSOR_COM_VEL),
            com_angmom=sensor_slice(SENSOR_COM_ANGMOM),
            ankle_force=tuple(sensor_slice(n) for n in SENSOR_ANKLE_FORCE),
            ankle_torque=tuple(sensor_slice(n) for n in SENSOR_ANKLE_TORQUE),
            pelvis_pos=sensor_slice(SENSOR_PELVIS_POS),
            ankle_pos=tuple(sensor_slice(n) for n in SENSOR_ANKLE_POS),
            foot_quat=tuple(sensor_slice(n) for n in SENSOR_FOOT_QUAT),
            pelvis_quat=sensor_slice(SENSOR_PELVIS_QUAT),
            pelvis_gyro=sensor_slice(SENSOR_PELVIS_GYRO),
            drive_q=sensor_run([f"{j}_q" for j in DRIVE_JOINTS]),
            drive_qd=sensor_run([f"{j}_qd" for j in DRIVE_JOINTS]),
        ),
        timestep_s=float(m.opt.timestep),
    )


_IDS = _resolve()
NQ: int = _IDS["nq"]
NV: int = _IDS["nv"]
NU: int = _IDS["nu"]
NSENSORDATA: int = _IDS["nsensordata"]
MASS_KG: float = _IDS["mass_kg"]
ROOT_BODY_ID: int = _IDS["root_body_id"]
TIMESTEP_S: float = _IDS["timestep_s"]
ACT_QPOS_ADR: np.ndarray = _IDS["act_qpos_adr"]  # (NU,) qpos address of each actuator's joint
ACT_DOF_ADR: np.ndarray = _IDS["act_dof_adr"]  # (NU,) dof address of each actuator's joint
ACT_CTRL_RANGE: np.ndarray = _IDS["act_ctrl_range"]  # (NU, 2) [rad]
LEG_QPOS_ADR: np.ndarray = _IDS["leg_qpos_adr"]  # (2, 6)
LEG_ACT_ID: np.ndarray = _IDS["leg_act_id"]  # (2, 6)
ARM_ACT_ID: np.ndarray = _IDS["arm_act_id"]  # (2, 4)
WAIST_ACT_ID: np.ndarray = _IDS["waist_act_id"]  # (2,)
LEG_RANGE: np.ndarray = _IDS["leg_range"]  # (2, 6, 2) [rad]
ARM_RANGE: np.ndarray = _IDS["arm_range"]  # (2, 4, 2) [rad]
SENSOR_SLICES: dict = _IDS["sensor"]  # name -> (start, stop) into sensordata
