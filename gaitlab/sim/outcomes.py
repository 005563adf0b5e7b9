"""Outcome codes of a rollout, latched inside jit and saved with every result table.

The first failure ends a rollout's story: codes are latched with `latch`, so a later event never
overwrites an earlier one, and a NaN state becomes NAN instead of spreading into statistics.
"""

import enum

import jax.numpy as jnp


class Outcome(enum.IntEnum):
    """A rollout's outcome (int32 inside jit; the code in every result table)."""

    SUCCESS = 0  # upright (standing or walking) at the end of the episode
    FELL_INTO_GAP = 1  # a foot (or any body) reached the pit floor between footholds
    TIPPED = 2  # torso too low or too tilted
    NON_FOOT_CONTACT = 3  # a body other than a sole touched a stone
    NAN = 4  # the simulator state became non-finite
    INCOMPLETE = 5  # upright at the end, but short of the walk's goal (a sweep's walk
    # that did not reach the far side; a finite walk short of its steps)
    RUNNING = -1  # not failed yet (inside a rollout only; never in a result table)


# The codes by their module names (the members themselves).
SUCCESS, FELL_INTO_GAP, TIPPED = Outcome.SUCCESS, Outcome.FELL_INTO_GAP, Outcome.TIPPED
NON_FOOT_CONTACT, NAN, INCOMPLETE = Outcome.NON_FOOT_CONTACT, Outcome.NAN, Outcome.INCOMPLETE
RUNNING = Outcome.RUNNING

NAMES = {int(code): code.name.lower() for code in Outcome if code != Outcome.RUNNING}
CODES = {name: code for code, name in NAMES.items()}


def latch(outcome, failure_time_s, event_code, event, time_s):
    """Record `event_code` at `time_s` if `event` is true and nothing has failed yet.

    outcome: () int32, RUNNING until the first failure. Returns (outcome, failure_time_s).
    """
    first = (outcome == RUNNING) & event
    return (
        jnp.where(first, event_code, outcome).astype(jnp.int32),
        jnp.where(first, time_s, failure_time_s),
    )


def finish(outcome):
    """Outcome at the end of an episode: RUNNING becomes SUCCESS."""
    return jnp.where(outcome == RUNNING, SUCCESS, outcome).astype(jnp.int32)


def name(code: int) -> str:
    """Name of an outcome code; ValueError for an unknown one."""
    try:
        return NAMES[int(code)]
    except KeyError:
        raise ValueError(f"outcome: unknown code {code}; expected one of {sorted(NAMES)}") from None
