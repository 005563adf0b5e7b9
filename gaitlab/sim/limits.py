"""The ranges of the numbers a simulation takes, shared by every input that reaches one (a sweep
spec, a push trial, the `gaitlab` command): every number reaches the device as float32, seeds
as uint32, and pushes and gaps have physical bounds. No imports, so the command's parser can
use them and stay fast."""

FLOAT32_MAX = float.fromhex("0x1.fffffep+127")  # numpy.finfo(numpy.float32).max, 3.40e38
MAX_SEED = 2**32 - 1  # jax.random.PRNGKey takes a uint32 seed
# Physical bounds: 1e5 N is some 80 times the robot's weight, 10 m some 10 step lengths.
MAX_PUSH_FORCE_N = 1e5
MAX_GAP_WIDTH_M = 10.0
