"""Shared test set-up: CPU JAX, float64 and strict ranks for the math tests, hypothesis profile,
one compilation cache for the whole run, the cycle collector's threshold for tracing, and the
order and grouping of the files on pytest-xdist's workers."""

import gc
import os
import shutil
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")

import jax  # noqa: E402
import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

# Tests that build the same computation through their own jit (a CLI command and the function
# it calls, a decision in two files) compile it once per run: XLA's executable is kept in a
# folder that the run's processes (the pytest-xdist workers inherit the variable) share and
# that is removed when the run ends, so a run starts with none. Tracing is not skipped, and
# the executable is the one XLA compiles for that computation.
_CACHE_ENV = "GAITLAB_TEST_COMPILATION_CACHE"
_CACHE_SETTINGS = {
    "jax_compilation_cache_dir": None,  # the run's folder, set below
    "jax_persistent_cache_min_compile_time_secs": 0.5,
    "jax_persistent_cache_min_entry_size_bytes": 0,
}


def pytest_configure(config):
    if _CACHE_ENV not in os.environ:  # the run's first process (xdist's controller)
        os.environ[_CACHE_ENV] = tempfile.mkdtemp(prefix="gaitlab-test-xla-")
        config._gaitlab_owns_cache = True
    # Set in the environment too, so that the processes the tests start (the command line, the
    # host pool's workers) read and write the same cache.
    cache = dict(_CACHE_SETTINGS, jax_compilation_cache_dir=os.environ[_CACHE_ENV])
    for name, value in cache.items():
        os.environ[name.upper()] = str(value)
        jax.config.update(name, value)
    # JAX's tracing makes millions of short-lived objects, and at Python's default threshold
    # (700 allocations) the cycle collector runs thousands of times a trace: at 50000 the MJX
    # programs trace in about two thirds of the time (tests/mjx_batch.py's: 22 s -> 15 s).
    gc.set_threshold(50_000, 50, 50)


# The longest files (minutes each: MJX compiles), first: with `make test`'s --dist loadfile
# --no-loadscope-reorder the two workers take the files in this order, so that neither ends on
# a long file while the other idles (xdist's default order puts the files with most tests first).
LONG_FIRST = (
    "test_brax_env.py",
    "test_push.py",
    "test_angular_impulse.py",
    "test_controller.py",
    "test_paper_ditch_long.py",
    "test_lipm_sim.py",
    "test_footstep.py",
    "test_cli_inputs.py",
    "test_strategy_dispatch.py",
    "test_footstep_rounding.py",
    "test_polygon_capacity.py",
    "test_qp.py",
)


# Test files that share a compiled program (a module of tests/ that each of them imports, its
# function cached per process, or one function jitted at the same shapes and dtypes in each):
# `make test`'s --dist loadfile gives each group, like a file, to one worker, which then
# compiles the program once.
SHARED_PROGRAMS = {
    "test_push.py": "mjx_batch.py",
    "test_brax_env.py": "mjx_batch.py",
    "test_paper_ditch_long.py": "mjx_batch.py",
    "test_angular_impulse.py": "mjx_batch.py",
    "test_footstep.py": "decisions.py",  # decide_footstep, single and batched, both dtypes
    "test_footstep_rounding.py": "decisions.py",
    # gaitlab.sim.mujoco_c.jit_tick on 4 regions of 8 rows, as test_push.py's MuJoCo C rollout
    "test_controller.py": "mjx_batch.py",
    "test_walk.py": "mjx_batch.py",
    # gaitlab.sim.pendulum.batched_rollout's 2 s sweep (batches of 8) and one-step programs
    "test_rerun.py": "pendulum",
    "test_lipm_sim.py": "pendulum",
    "test_methods_lipm.py": "pendulum",
    "test_input_checks.py": "pendulum",
    "test_sweep_lipm.py": "pendulum",
}


@pytest.hookimpl(optionalhook=True)  # the hook exists where pytest-xdist is loaded
def pytest_xdist_make_scheduler(config, log):
    if config.getvalue("dist") != "loadfile":
        return None  # xdist's own scheduler for the other modes
    from xdist.scheduler import LoadFileScheduling

    class SharedProgramScheduling(LoadFileScheduling):
        def _split_scope(self, nodeid):
            path = nodeid.split("::", 1)[0]
            return SHARED_PROGRAMS.get(path.rsplit("/", 1)[-1], path)

    return SharedProgramScheduling(config, log)


def pytest_collection_modifyitems(config, items):
    if hasattr(config, "workerinput"):  # an xdist worker: its collection is the queue
        rank = {name: i for i, name in enumerate(LONG_FIRST)}
        items.sort(key=lambda item: rank.get(item.path.name, len(LONG_FIRST)))


def pytest_unconfigure(config):
    if getattr(config, "_gaitlab_owns_cache", False):
        shutil.rmtree(os.environ.pop(_CACHE_ENV), ignore_errors=True)
        for name in _CACHE_SETTINGS:
            os.environ.pop(name.upper(), None)


settings.register_profile(
    "gaitlab",
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("gaitlab")


@pytest.fixture
def x64():
    """Run a test with 64-bit JAX types (float64 references) and strict rank promotion."""
    with jax.enable_x64(True), jax.numpy_rank_promotion("raise"):
        yield
