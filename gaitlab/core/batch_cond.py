"""A branch that still skips its work under `vmap` when no env of the batch takes it.

Under `vmap`, `lax.cond` with a batched predicate becomes a select: both branches run for
every env, every tick. Some of the controller's branches are rare (the reachable regions of
Fig. 4 are clipped once per lift-off, the footstep decision runs only in single support, a
strategy other than the paper's only in the envs that use it), so `when` runs its branch only
on ticks where at least one env of the batch takes it:
`lax.cond(any(pred), where(pred, fn(...), otherwise), otherwise)`.

The other branch is a value, not a function: an env that does not take the branch gets
`otherwise` as it came in, so its result cannot depend on whether another env of the batch
took it (batch size, chunking and sharding leave every env's result bit for bit the same).

A branch that few envs take on most ticks, though many ticks have one (the clip: with 16384
envs some env lifts off on 364 of the bench's 400 ticks; at batch 1024, 24 of its 27 ticks with
a lift-off had 1-13), can be `sparse`: on ticks where at most 1/SPARSE_SHARE of the batch takes
it, fn runs on those envs alone, gathered into batch // SPARSE_SHARE lanes and scattered back.
"""

import contextlib

import jax
import jax.numpy as jnp
from jax.custom_batching import custom_vmap

try:  # private, for the compiled module's source lines only (see _live_source)
    from jax._src import source_info_util as _source_info
except ImportError:  # a JAX without it: the branch's operations name `when`'s call instead
    _source_info = None


SPARSE_SHARE = 16


def when(pred, fn, otherwise, *operands, sparse: bool = False):
    """fn(*operands) where pred holds, else `otherwise` (a pytree shaped like fn's output).

    One env: `lax.cond`. Under vmap with a batched pred: fn runs for the whole batch on ticks
    where some env's pred holds, not at all on the others; with sparse, on ticks where at most
    batch // SPARSE_SHARE envs take it, for those envs only (batches of SPARSE_SHARE or more).
    fn must be a function of its operands alone (batched values closed over are not allowed by
    `custom_vmap`).
    """

    @custom_vmap
    def branch(p, other, *ops):
        return jax.lax.cond(p, lambda: fn(*ops), lambda: other)

    @branch.def_vmap
    def rule(axis_size, in_batched, p, other, *ops):
        p_batched, other_batched, *ops_batched = in_batched
        other = jax.tree.map(
            lambda x, b: x if b else _broadcast(x, axis_size), other, other_batched
        )
        axes = jax.tree.map(lambda b: 0 if b else None, tuple(ops_batched))

        def taken():
            with _live_source():
                out = jax.vmap(fn, in_axes=axes, axis_size=axis_size)(*ops)
            if not p_batched:
                return out
            return jax.tree.map(lambda a, b: jnp.where(_expand(p, a), a, b), out, other)

        slots = axis_size // SPARSE_SHARE
        if not (sparse and p_batched and slots > 0):
            out = jax.lax.cond(jnp.any(p), taken, lambda: other)
            return out, jax.tree.map(lambda _: True, out)

        def taken_sparse():
            """fn on the envs taking the branch, gathered into `slots` lanes (an unused lane
            repeats the last env and is dropped on the way back)."""
            lanes = jnp.nonzero(p, size=slots, fill_value=axis_size)[0]
            gathered = jax.tree.map(
                lambda x, b: jnp.take(x, lanes, axis=0, mode="clip") if b else x,
                tuple(ops),
                tuple(ops_batched),
            )
            with _live_source():
                out = jax.vmap(fn, in_axes=axes, axis_size=slots)(*gathered)
            return jax.tree.map(lambda o, g: o.at[lanes].set(g, mode="drop"), other, out)

        n = jnp.sum(p)
        case = jnp.where(n == 0, 0, jnp.where(n <= slots, 1, 2))
        out = jax.lax.switch(case, [lambda: other, taken_sparse, taken])
        return out, jax.tree.map(lambda _: True, out)

    try:
        return branch(pred, otherwise, *operands)
    except AssertionError as e:  # custom_vmap's own check, which says no more than this
        raise TypeError(
            "batch_cond.when: custom_vmap refused fn, most often because fn closes over a value "
            "that vmap batches; pass such values to fn as operands"
        ) from e


@contextlib.contextmanager
def _live_source():
    """A context in which new operations record the Python stack as their source, the name
    stack (the named scopes) kept. A rule run while JAX batches a traced body (a scan's under
    vmap) otherwise records `when`'s call for every operation of fn, and `gaitlab bench
    profile` could not tell the branch's parts apart. Metadata only: the program is the same.
    (JAX's user_context cannot clear a traceback, hence its context set directly.)"""
    state = getattr(_source_info, "_source_info_context", None)
    if state is None or not hasattr(_source_info, "SourceInfo"):
        yield
        return
    prev = state.context
    state.context = _source_info.SourceInfo(None, prev.name_stack)
    try:
        yield
    finally:
        state.context = prev


def _broadcast(x, n):
    """x (a value not batched, perhaps a Python scalar) with a leading batch axis of size n."""
    return jnp.broadcast_to(x, (n,) + jnp.shape(x))


def _expand(p, a):
    """p (B,) reshaped to broadcast against a (B, ...)."""
    return p.reshape(p.shape + (1,) * (a.ndim - 1))
