"""batch_cond.when against lax.cond: the same values for one env, under vmap (some envs taking
the branch, none, all, a predicate shared by the batch) and under two vmaps; an env that does
not take the branch gets `otherwise` whatever the others do; the branch skipped when no env
takes it; a batched value closed over is a clear error."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitlab.bench import profile as bench_profile
from gaitlab.core import batch_cond


def _fn(x, y):
    return {"a": x * 2.0 + y, "n": jnp.sum(x > 1.0).astype(jnp.int32)}


def _otherwise(x):
    return {"a": x - 1.0, "n": jnp.int32(-1)}


def _ours(p, x, y):
    return batch_cond.when(p, _fn, _otherwise(x), x, y)


def _ref(p, x, y):
    return jax.lax.cond(p, _fn, lambda x, y: _otherwise(x), x, y)


X = jnp.arange(8.0, dtype=jnp.float32).reshape(4, 2)
Y = jnp.asarray([0.5, -1.0], jnp.float32)


def _same(a, b):
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        np.testing.assert_array_equal(a[k], b[k])


def test_one_env_is_lax_cond():
    for p in (True, False):
        _same(_ours(p, X[1], Y), _ref(p, X[1], Y))


@pytest.mark.parametrize("pred", [[True, False, True, False], [False] * 4, [True] * 4])
def test_batched_predicate_matches_lax_cond(pred):
    p = jnp.asarray(pred)
    ours = jax.jit(jax.vmap(_ours, in_axes=(0, 0, None)))(p, X, Y)
    _same(ours, jax.vmap(_ref, in_axes=(0, 0, None))(p, X, Y))


@pytest.mark.slow
def test_shared_predicate_unbatched_otherwise_and_two_vmaps():
    for p in (True, False):
        _same(
            jax.vmap(_ours, in_axes=(None, 0, None))(p, X, Y),
            jax.vmap(_ref, in_axes=(None, 0, None))(p, X, Y),
        )
    const = {"a": jnp.zeros(2), "n": jnp.int32(7)}  # otherwise not batched
    p2 = jnp.asarray([True, False])
    got = jax.vmap(lambda p, x: batch_cond.when(p, _fn, const, x, Y))(p2, X[:2])
    _same(
        got, {"a": jnp.stack([X[0] * 2.0 + Y, jnp.zeros(2)]), "n": jnp.asarray([0, 7], jnp.int32)}
    )
    flag = jax.vmap(lambda p, x: batch_cond.when(p, lambda x: x[0] > 1.0, jnp.asarray(False), x))
    np.testing.assert_array_equal(flag(p2, X[1:3]), [True, False])
    p = jnp.asarray([[True, False, False, False], [False] * 4])
    xs = jnp.stack([X, X + 1.0])
    _same(
        jax.vmap(jax.vmap(_ours, in_axes=(0, 0, None)), in_axes=(0, 0, None))(p, xs, Y),
        jax.vmap(jax.vmap(_ref, in_axes=(0, 0, None)), in_axes=(0, 0, None))(p, xs, Y),
    )


def _ours_sparse(p, x, y):
    return batch_cond.when(p, _fn, _otherwise(x), x, y, sparse=True)


@pytest.mark.slow
@pytest.mark.parametrize("taking", [[], [5], [0, 63], [3, 17, 40, 62], [1, 2, 3, 4, 5], "all"])
def test_sparse_branch_matches_lax_cond(taking):
    """Batch 64, 4 lanes for the sparse path: none, 1, 2 and 4 envs take it there (the edges
    included), 5 and all take the dense path."""
    b = 64
    x = jnp.arange(2.0 * b, dtype=jnp.float32).reshape(b, 2) / 7.0
    p = (
        jnp.ones(b, bool)
        if taking == "all"
        else jnp.zeros(b, bool).at[jnp.asarray(taking, jnp.int32)].set(True)
    )
    assert b // batch_cond.SPARSE_SHARE == 4
    ours = jax.jit(jax.vmap(_ours_sparse, in_axes=(0, 0, None)))(p, x, Y)
    _same(ours, jax.vmap(_ref, in_axes=(0, 0, None))(p, x, Y))


def test_an_env_not_taking_the_branch_gets_otherwise_whatever_the_others_do():
    f = jax.jit(jax.vmap(_ours, in_axes=(0, 0, None)))
    alone = f(jnp.asarray([False, False, False, False]), X, Y)
    mixed = f(jnp.asarray([True, False, True, True]), X, Y)
    for k in alone:
        np.testing.assert_array_equal(alone[k][1], mixed[k][1])


def test_branch_skipped_when_no_env_takes_it():
    """fn's callback runs on a batch with one env taking the branch, not on one with none."""
    calls = []

    def counted(x, y):
        jax.debug.callback(lambda: calls.append(1))
        return _fn(x, y)

    f = jax.jit(jax.vmap(lambda p, x: batch_cond.when(p, counted, _otherwise(x), x, Y)))
    jax.block_until_ready(f(jnp.asarray([False, True, False, False]), X))
    assert calls
    calls.clear()
    jax.block_until_ready(f(jnp.zeros(4, bool), X))
    assert not calls


def test_a_batched_value_closed_over_is_a_clear_error():
    def f(x, y):
        return batch_cond.when(x > 0, lambda a: a + y, x, x)  # y batched, closed over

    with pytest.raises(TypeError, match="closes over a value that vmap batches"):
        jax.vmap(f)(jnp.arange(3.0), jnp.ones(3))
    # Passed as an operand it works.
    out = jax.vmap(lambda x, y: batch_cond.when(x > 0, lambda a, b: a + b, x, x, y))(
        jnp.arange(3.0), jnp.ones(3)
    )
    np.testing.assert_array_equal(out, [0.0, 2.0, 3.0])


def test_a_branch_batched_inside_a_scan_keeps_its_own_source_lines():
    # Batched inside a traced body, the branch's operations would all name `when`'s call as
    # their source; bench profile's sources need fn's own lines (metadata only).

    def scanned(branch):
        return lambda p, x: jax.lax.scan(
            lambda c, _: (branch(p, c, c)["a"], None), x, None, length=2
        )[0]

    pred = jnp.array([True, False, True, False])
    compiled = jax.jit(jax.vmap(scanned(_ours))).lower(pred, X).compile()
    paths = bench_profile.hlo_sources(compiled.as_text()).values()
    assert any(path and path[-1].split(":")[1] == "_fn" for path in paths)
    np.testing.assert_array_equal(compiled(pred, X), jax.vmap(scanned(_ref))(pred, X))
