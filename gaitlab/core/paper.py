"""The paper's numbers in one place: Kojio et al.'s robot, push and limits, and the authors'
public controller's constants (hrpsys-based C++), so that gaitlab's defaults cite them once."""

JAXON_MASS_KG = 127.0  # JAXON, the paper's robot: 1.88 m, 127 kg, 33 DoF
CONTROL_PERIOD_S = 0.002  # footstep modification at 500 Hz

# The paper's push in front of the ditch (Sec. V-C, Figs. 7-8): 400 N for 0.1 s on the upper body.
PAPER_PUSH_FORCE_N = 400.0
PAPER_PUSH_DURATION_S = 0.1
PAPER_DITCH_WIDTH_M = 0.35
NOMINAL_STEP_CYCLE_S = 0.7

# The authors' public controller.
MIN_STEP_TIME_S = 0.5  # shortest step time
MIN_REMAINING_S = 0.2  # the decision is frozen below this remaining swing time
MAX_STEP_TIME_S = 2.0  # longest step time
SHRINK_MARGIN_M = 0.03  # foothold shrink
TORQUE_MAX_NM = 1000.0  # COG torque clamp

# JAXON's sole (a later JSK controller): x in [-0.095, 0.115] m, y in [-0.065, 0.065] m around
# the ankle, and its safe sole, +-0.075 x +-0.055 m around the sole centre.
SOLE_X_M = (-0.095, 0.115)
SOLE_Y_M = (-0.065, 0.065)
SOLE_HALF_M = (0.5 * (SOLE_X_M[1] - SOLE_X_M[0]), 0.5 * (SOLE_Y_M[1] - SOLE_Y_M[0]))  # [m]
SAFE_SOLE_HALF_M = (0.075, 0.055)


def scaled_push_force_n(mass_kg: float) -> float:
    """The paper's push force scaled by mass from JAXON to a robot of mass_kg [N]."""
    return PAPER_PUSH_FORCE_N * mass_kg / JAXON_MASS_KG
