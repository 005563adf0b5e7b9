"""The lipm backend against one-step capturability theory, and its outcome codes and invariants.

Two compiled rollouts: the one-step configuration on its boundary grid, and the backend's own
2 s configuration in the sweeps' batches of 8 (shared with the suite's 2 s pendulum sweeps).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitlab import terrain
from gaitlab.core import capturability, footstep
from gaitlab.sim import outcomes, pendulum, sharding
from gaitlab.sim.pendulum import LipmInputs
from gaitlab.sweep import backend_lipm
from gaitlab.terrain import regions

PUSH_S = 0.01  # short pushes: the impulse J is what matters (closed form)
ONE_STEP = pendulum.LipmConfig(
    episode_s=2.0,
    foot_spacing_m=0.0,
    max_steps=1,
    velocity_noise_mps=0.0,
    reach=regions.ReachableRect(x_min_m=-0.3, x_max_m=0.7, y_min_m=-0.1, y_max_m=0.1),
)
# Stepping in place: the lipm backend's configuration of a 2 s sweep, in its batches of 8 (the
# other 2 s pendulum sweeps of the suite: one compiled rollout).
STEPPING = backend_lipm.config_for(2.0)
BATCH = {ONE_STEP: 48, STEPPING: 8}  # rollouts per call (ONE_STEP: the boundary grid)


def run(
    cfg,
    strategy,
    impulse_ns,
    gap_m,
    onset_s=0.0,
    duration_s=PUSH_S,
    direction_rad=0.0,
    key_ids=None,
):
    """Run len(impulse_ns) <= BATCH[cfg] rollouts (padded to it) and return the results."""
    n, batch = len(impulse_ns), BATCH[cfg]
    pad = lambda x: np.concatenate(
        [np.asarray(x, np.float64), np.full(batch - n, np.asarray(x)[-1])]
    )  # noqa
    gaps = pad(np.broadcast_to(gap_m, (n,)))
    ids = np.arange(batch) if key_ids is None else pad(key_ids).astype(np.int64)
    env = LipmInputs(
        regions=backend_lipm.region_sets(cfg, {"kind": "ditch"}, gaps, np.zeros(batch)),
        strategy=jnp.full(batch, int(footstep.strategy_from_name(strategy)), jnp.int32),
        push_force_n=jnp.asarray(pad(np.asarray(impulse_ns) / duration_s), jnp.float32),
        push_duration_s=jnp.full(batch, duration_s, jnp.float32),
        push_direction_rad=jnp.asarray(pad(np.broadcast_to(direction_rad, (n,))), jnp.float32),
        push_onset_s=jnp.full(batch, onset_s, jnp.float32),
        key=jax.vmap(lambda i: jax.random.fold_in(jax.random.PRNGKey(0), i))(jnp.asarray(ids)),
    )
    out = jax.device_get(pendulum.batched_rollout(cfg)(sharding.shard_rows(env)))  # as the backend
    return {k: np.asarray(v)[:n] for k, v in out.items()}


GAPS = np.array([0.1, 0.3, 0.5])  # the far side is within reach for the first two only
IMPULSES = np.arange(30.0, 125.0, 6.0)  # 16 impulses [N s], grid step 6 N s


def boundary(cfg, strategy):
    """Largest successful impulse per gap, from one batch over the (gap, impulse) grid."""
    g, j = np.meshgrid(GAPS, IMPULSES, indexing="ij")
    out = run(cfg, strategy, j.ravel(), g.ravel())
    ok = (out["outcome"] == outcomes.SUCCESS).reshape(g.shape)
    # Success must be a monotone function of the impulse: a prefix of the grid.
    for row in ok:
        assert not np.any(row[1:] & ~row[:-1]), row
    return np.array([IMPULSES[row].max() if row.any() else 0.0 for row in ok])


@pytest.fixture(scope="module")
def boundaries():
    return {s: boundary(ONE_STEP, s) for s in ("position+region", "position+time", "full")}


def analytic(step_time_s):
    w = float(np.sqrt(9.80665 / ONE_STEP.com_height_m))
    shrink = regions.SHRINK_MARGIN_M + pendulum.SOLE_HALF_M[0]  # the regions hold the sole
    reach = capturability.farthest_landing_m(GAPS, terrain.EDGE_X_M, shrink, ONE_STEP.reach.x_max_m)
    return capturability.max_impulse_ns(
        ONE_STEP.mass_kg, w, pendulum.SOLE_HALF_M[0], reach, step_time_s
    )


@pytest.mark.slow
def test_success_boundary_matches_one_step_capturability(boundaries):
    """position+time (CCR + RCR, no flywheel) recovers exactly the one-step capturable pushes."""
    expected = analytic(ONE_STEP.min_step_time_s)
    step = IMPULSES[1] - IMPULSES[0]
    assert np.all(np.abs(boundaries["position+time"] - expected) <= step), (
        boundaries["position+time"],
        expected,
    )
    # The ditch matters: beyond reach, the boundary drops to the near edge's.
    assert boundaries["position+time"][2] < boundaries["position+time"][0]


@pytest.mark.slow
def test_fixed_step_time_boundary_matches_its_closed_form(boundaries):
    expected = analytic(ONE_STEP.step_time_s)
    step = IMPULSES[1] - IMPULSES[0]
    assert np.all(np.abs(boundaries["position+region"] - expected) <= step)


@pytest.mark.slow
def test_step_time_change_and_flywheel_move_the_boundary_out(boundaries):
    assert np.all(boundaries["position+time"] > boundaries["position+region"])
    assert np.all(boundaries["full"] > boundaries["position+time"])


@pytest.mark.slow
def test_each_failure_code_is_produced_by_its_scenario():
    # Stepping in place, pushed 0.1 s: position ignores the ditch and steps into it; none keeps
    # its nominal step and tips; full recovers across the ditch.
    impulses = np.array([70.0, 200.0, 70.0])
    pos = run(STEPPING, "position", impulses[:1], 0.35, onset_s=0.2, duration_s=0.1)
    assert pos["outcome"][0] == outcomes.FELL_INTO_GAP
    none = run(STEPPING, "none", impulses[1:2], 0.35, onset_s=0.2, duration_s=0.1)
    assert none["outcome"][0] == outcomes.TIPPED and np.isfinite(none["failure_time_s"][0])
    # full: the far side of a 0.35 m ditch is beyond reach (it starts a half sole and the
    # shrink past the edge), so it answers with a short step and COG torque, as the paper's
    # first push; across a 0.2 m ditch it takes the long step, as the second push.
    short = run(STEPPING, "full", impulses[2:], 0.35, onset_s=0.2, duration_s=0.1)
    assert short["outcome"][0] == outcomes.SUCCESS and np.isnan(short["failure_time_s"][0])
    assert short["first_landing_x_m"][0] < terrain.EDGE_X_M and short["max_cog_torque_nm"][0] > 0
    long = run(STEPPING, "full", impulses[2:], 0.2, onset_s=0.2, duration_s=0.1)
    assert long["outcome"][0] == outcomes.SUCCESS
    assert long["first_landing_x_m"][0] > terrain.EDGE_X_M + 0.2
    for full in (short, long):
        assert full["landings_in_region"][0] == full["landings_total"][0]
    nan = run(STEPPING, "full", np.array([np.nan]), 0.35, onset_s=0.2, duration_s=0.1)
    assert nan["outcome"][0] == outcomes.NAN
    # NaN stops at the outcome code: every statistic stays finite (first_* are NaN only
    # because no landing happened; impulse_ns echoes the input).
    assert all(
        np.isfinite(v[0])
        for k, v in nan.items()
        if k not in ("failure_time_s", "impulse_ns") and not k.startswith("first_")
    )


@pytest.mark.slow
def test_a_rollout_does_not_depend_on_its_batch_neighbours():
    impulses = np.linspace(0.0, 90.0, 8)
    together = run(STEPPING, "full", impulses, 0.35, onset_s=0.2, duration_s=0.1)
    alone = run(STEPPING, "full", impulses[5:6], 0.35, onset_s=0.2, duration_s=0.1, key_ids=[5])
    for k in together:
        np.testing.assert_allclose(alone[k][0], together[k][5], rtol=1e-6, equal_nan=True)


@pytest.mark.slow
def test_statistics_agree_with_the_decisions():
    out = run(STEPPING, "full", np.array([0.0, 60.0, 90.0]), 0.35, onset_s=0.2, duration_s=0.1)
    assert out["steps_to_recover"][0] == 0 and out["max_cog_torque_nm"][0] == 0
    assert np.all(out["steps_to_recover"][1:] >= 1)
    assert np.all(out["max_cog_torque_nm"] <= STEPPING.torque_max_nm + 1e-3)
    cases = np.stack([out[f"case_counts_{c}"] for c in footstep.CASE_LABELS], axis=1)
    assert cases[0, 0] > 0 and cases[0, 1:].sum() == 0  # no push: case (a) only
    np.testing.assert_allclose(out["impulse_ns"], [0.0, 60.0, 90.0], rtol=1e-6)


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="step_time_s"):
        pendulum.LipmConfig(step_time_s=0.3)
    with pytest.raises(ValueError, match="mass_kg"):
        pendulum.LipmConfig(mass_kg=-1.0)
    with pytest.raises(ValueError, match="max_steps"):
        pendulum.LipmConfig(max_steps=-2)
