"""Shared test set-up: CPU JAX, float64 and strict ranks for the math tests, hypothesis profile."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")

import jax  # noqa: E402
import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile(
    "gaitlab", max_examples=200, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("gaitlab")


@pytest.fixture
def x64():
    """Run a test with 64-bit JAX types (float64 references) and strict rank promotion."""
    with jax.enable_x64(True), jax.numpy_rank_promotion("raise"):
        yield
