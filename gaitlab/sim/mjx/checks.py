"""The failure events of an MJX step, latched into outcome codes by the rollout: a non-finite
state, a sole in a gap (below the lowest stone top by GAP_DEPTH_M), a body other than a foot
touching a stone (its origin within NON_FOOT_MARGIN_M of a stone box), tipped (pelvis too low
above the lowest sole, or too tilted); and the contacts MJX's caps would drop."""

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from gaitlab.sim import outcomes
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx.inputs import MjxInputs

GAP_DEPTH_M = 0.10  # a sole sphere this far below the lowest stone top is in a gap
NON_FOOT_MARGIN_M = 0.05  # a non-foot body origin this close to a stone box touches it
TIP_PELVIS_HEIGHT_M = 0.6  # pelvis above the lowest sole contact; below it the robot tipped
TIP_TILT_RAD = 0.5  # pelvis tilt beyond which the robot tipped


def inside_box(points, center, rot, half, margin):
    """(P, K) bool: point p within `margin` of box k (center (K,3), rot (K,3,3), half (K,3))."""
    local = jnp.einsum("kji,pkj->pki", rot, points[:, None, :] - center[None])
    return jnp.all(jnp.abs(local) <= half[None] + margin, axis=-1)


def failure_events(env: MjxInputs, d: mjx.Data, ids: mjx_scene.Ids):
    """(code, event) for this step's failure events, in latching priority order."""
    finite = jnp.all(jnp.isfinite(d.qpos)) & jnp.all(jnp.isfinite(d.qvel))
    sole_z = d.geom_xpos[jnp.asarray(ids.sole_geoms), 2]
    in_gap = jnp.min(sole_z) < env.top_min_z_m - GAP_DEPTH_M
    bodies = d.xpos[jnp.asarray(ids.non_foot_bodies)]
    touch = (
        inside_box(bodies, env.stone_center_m, env.stone_rot, env.stone_half_m, NON_FOOT_MARGIN_M)
        & env.stone_active[None]
    )
    up_z = 1.0 - 2.0 * (d.qpos[4] ** 2 + d.qpos[5] ** 2)
    # Pelvis height above the lowest sole contact (not above the highest stone top, which a
    # layout with a tall stone beside the path would make a failure at once).
    low = d.qpos[2] - jnp.min(sole_z) < TIP_PELVIS_HEIGHT_M
    tipped = low | (up_z < jnp.cos(TIP_TILT_RAD))
    return [
        (outcomes.NAN, ~finite),
        (outcomes.FELL_INTO_GAP, in_gap),
        (outcomes.NON_FOOT_CONTACT, jnp.any(touch)),
        (outcomes.TIPPED, tipped),
    ]


def contacts_dropped(
    m: mjx.Model,
    d: mjx.Data,
    max_contact_points: int = mjx_scene.CONTACT_CAP,
    max_geom_pairs: int = mjx_scene.CONTACT_CAP,
):
    """(penetrating, dropped): () int32 counts of d's penetrating contacts (dist < 0) and of
    those that MJX's caps (stones.scene_spec) would drop, applied to d's contacts as MJX does:
    the sphere-box pairs nearest by bounding sphere, then the deepest contacts overall. In an
    uncapped run this measures what the caps lose; in a capped run it is 0 by construction.
    """
    c = d._impl.contact
    n = c.dist.shape[0]
    if n == 0:
        return jnp.zeros((), jnp.int32), jnp.zeros((), jnp.int32)
    penetrating = c.dist < 0.0
    box = jnp.asarray(m.geom_type)[c.geom[:, 1]] == int(mujoco.mjtGeom.mjGEOM_BOX)
    bound = (
        jnp.linalg.norm(d.geom_xpos[c.geom[:, 0]] - d.geom_xpos[c.geom[:, 1]], axis=-1)
        - m.geom_rbound[c.geom[:, 0]]
        - m.geom_rbound[c.geom[:, 1]]
    )
    kept = jnp.ones(n, bool)
    if 0 < max_geom_pairs < n:
        _, idx = jax.lax.top_k(-jnp.where(box, bound, jnp.inf), max_geom_pairs)
        kept = ~box | jnp.zeros(n, bool).at[idx].set(True)
    if 0 < max_contact_points < n:
        _, idx = jax.lax.top_k(-jnp.where(kept, c.dist, jnp.inf), max_contact_points)
        kept = jnp.zeros(n, bool).at[idx].set(True)
    return (jnp.sum(penetrating).astype(jnp.int32), jnp.sum(penetrating & ~kept).astype(jnp.int32))
