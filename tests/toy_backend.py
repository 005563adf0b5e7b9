"""A tiny deterministic JAX backend for the sweep engine's tests (no physics).

A rollout succeeds iff its push impulse plus seeded noise stays below a capacity that grows with
the strategy code and shrinks with the gap width; failures are FELL_INTO_GAP for wide gaps, TIPPED
otherwise. Without a push there is no landing (NaN landing point). Noise comes from
grid.rollout_key only, so results depend on the rollout alone.
Tests register it as sim = "toy" with the `toy_registered` fixture. With the environment variable
TOY_KILL_AFTER_CALLS=k set, the process kills itself (SIGKILL) when called for the (k+1)-th batch;
with TOY_CALL_DELAY_S=t, each batch takes t seconds longer (a slow sweep for tests of two
processes at once).
"""

import functools
import os
import signal
import sys
import time

import jax
import jax.numpy as jnp
import pytest

from gaitlab.sim import outcomes, sharding
from gaitlab.sweep import backends, grid

STEPS_PER_ROLLOUT = 100
devices_used = set()  # devices holding the outcomes of the last batch
calls = []  # rollout ids of each batch run in this process (valid rows only)


@functools.partial(jax.jit, static_argnames="seed")
def _rollouts(cells, seed):
    keys = jax.vmap(grid.rollout_key, in_axes=(None, 0))(seed, cells["rollout_id"])
    noise = jax.vmap(lambda k: jax.random.normal(k, (2,)))(keys)
    impulse_ns = cells["push_force_n"] * cells["push_duration_s"]
    capacity_ns = 20.0 * (1.0 + cells["strategy"]) / (1.0 + 4.0 * cells["gap_width_m"])
    success = impulse_ns + 5.0 * noise[:, 0] < capacity_ns
    failed = jnp.where(cells["gap_width_m"] > 0.3, outcomes.FELL_INTO_GAP, outcomes.TIPPED)
    return {
        "outcome": jnp.where(success, outcomes.SUCCESS, failed).astype(jnp.int32),
        "failure_time_s": jnp.where(
            success, jnp.nan, cells["push_onset_s"] + 0.5 + 0.1 * jnp.abs(noise[:, 1])
        ),
        "steps_to_recover": jnp.where(success, 1 + (impulse_ns > 10.0), 0).astype(jnp.int32),
        "max_cog_torque_nm": jnp.abs(noise[:, 1]) * 100.0 * (cells["strategy"] == 4),
        "first_landing_x_m": jnp.where(impulse_ns > 0, 0.25 + 0.01 * impulse_ns, jnp.nan),
        "first_landing_y_m": 0.09 + 0.02 * noise[:, 1],
        "impulse_ns": impulse_ns,
        "case_counts_a": jnp.ones_like(cells["strategy"]),
        "case_counts_f": (cells["strategy"] == 4).astype(jnp.int32),
        "env_steps": jnp.full_like(cells["strategy"], STEPS_PER_ROLLOUT),
    }


def run_batch(spec, cells):
    if len(calls) >= int(os.environ.get("TOY_KILL_AFTER_CALLS", "1000000000")):
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(float(os.environ.get("TOY_CALL_DELAY_S", "0")))
    calls.append(cells["rollout_id"][cells["valid"]])
    results = _rollouts(
        sharding.shard_rows({k: v for k, v in cells.items() if k != "valid"}), spec.seed
    )
    devices_used.clear()
    devices_used.update(results["outcome"].sharding.device_set)
    return results


def compile_info(spec):
    return {"steps_per_rollout": STEPS_PER_ROLLOUT}


def gait_timing(spec):
    """A nominal step timing for the onset-phase figure: (initial shift, single, double) [s]."""
    return 0.5, 0.6, 0.1


def tiny_spec(**overrides) -> dict:
    """A TOML-shaped spec for the toy backend: 3 forces x 3 gaps x 2 strategies x 4 replicates."""
    data = dict(
        scenario="tiny",
        sim="toy",
        strategies=["none", "full"],
        replicates=4,
        episode_s=3.0,
        seed=0,
        batch_size=16,
        terrain={"kind": "ditch"},
        axes=dict(
            push_force_n=[0.0, 100.0, 200.0],
            gap_width_m=[0.1, 0.3, 0.5],
            push_direction_deg=[0.0],
            push_onset_s=[1.0],
            push_duration_s=[0.1],
        ),
    )
    data.update(overrides)
    return data


def interrupt(out, monkeypatch, after_calls: int, **overrides) -> None:
    """Run the tiny spec (with overrides) into out, stopped by a KeyboardInterrupt when the
    backend is called for batch after_calls + 1; `calls` is cleared before and after."""
    from gaitlab.sweep import engine, spec

    real = run_batch
    calls.clear()

    def interrupted(spec_, cells):
        if len(calls) == after_calls:
            raise KeyboardInterrupt
        return real(spec_, cells)

    with monkeypatch.context() as mp:
        mp.setattr(sys.modules[__name__], "run_batch", interrupted)
        with pytest.raises(KeyboardInterrupt):
            engine.run(spec.from_dict(tiny_spec(**overrides)), out, progress=False)
    calls.clear()


@pytest.fixture
def toy_registered(monkeypatch):
    """The toy backend registered as sim = "toy" for one test."""
    monkeypatch.setitem(backends.BACKENDS, "toy", "toy_backend")
    calls.clear()
