"""One-step success boundary of each strategy on the pendulum against the closed-form one-step
capturability bound (gaitlab.core.capturability): a push at standstill in front of a ditch, one
step allowed (LipmConfig.max_steps = 1, feet together, no velocity noise), the largest impulse
recovered per gap width over an impulse grid, beside J* = M w (h + L e^{-w T}) at the least step
time T_min and at the nominal step time (tests/test_lipm_sim.py's set-up on a finer grid).

Run from the repository root, e.g.:
    python sweeps/studies/methods/one_step.py [--step 2] [--strategies none,...,dcm-timing]
"""

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--step", type=float, default=2.0, help="impulse grid step [N s] (2)")
    parser.add_argument("--gaps", default="0.1,0.3,0.5", help="gap widths [m], comma-separated")
    parser.add_argument(
        "--strategies", default=None, help="comma-separated strategy names (default: all seven)"
    )
    args = parser.parse_args()

    import jax
    import jax.numpy as jnp
    import numpy as np

    from gaitlab import terrain
    from gaitlab.core import capturability, footstep
    from gaitlab.sim import outcomes, pendulum
    from gaitlab.sweep import backend_lipm
    from gaitlab.terrain import regions

    names = args.strategies.split(",") if args.strategies else list(footstep.STRATEGY_NAMES)
    codes = [int(footstep.strategy_from_name(s)) for s in names]
    gaps = np.array([float(g) for g in args.gaps.split(",")])
    impulses = np.arange(30.0, 130.0 + 1e-9, args.step)
    cfg = pendulum.LipmConfig(
        episode_s=2.0,
        foot_spacing_m=0.0,
        max_steps=1,
        velocity_noise_mps=0.0,
        reach=regions.ReachableRect(x_min_m=-0.3, x_max_m=0.7, y_min_m=-0.1, y_max_m=0.1),
    )
    push_s = 0.01  # a short pulse: the impulse is what the bound depends on
    s, g, j = (a.ravel() for a in np.meshgrid(codes, gaps, impulses, indexing="ij"))
    n = len(s)
    env = pendulum.LipmInputs(
        regions=backend_lipm.region_sets(cfg, {"kind": "ditch"}, g, np.zeros(n)),
        strategy=jnp.asarray(s, jnp.int32),
        push_force_n=jnp.asarray(j / push_s, jnp.float32),
        push_duration_s=jnp.full(n, push_s, jnp.float32),
        push_direction_rad=jnp.zeros(n, jnp.float32),
        push_onset_s=jnp.zeros(n, jnp.float32),
        key=jax.vmap(lambda i: jax.random.fold_in(jax.random.PRNGKey(0), i))(jnp.arange(n)),
    )
    out = jax.device_get(pendulum.batched_rollout(cfg)(env))
    ok = (np.asarray(out["outcome"]) == outcomes.SUCCESS).reshape(len(codes), len(gaps), -1)

    w = float(np.sqrt(9.80665 / cfg.com_height_m))
    reach = capturability.farthest_landing_m(
        gaps, terrain.EDGE_X_M, regions.SHRINK_MARGIN_M + pendulum.SOLE_HALF_M[0], cfg.reach.x_max_m
    )

    def bound(t):
        return capturability.max_impulse_ns(cfg.mass_kg, w, pendulum.SOLE_HALF_M[0], reach, t)

    print(
        f"one step, impulse grid {impulses[0]:g}-{impulses[-1]:g} N s step {args.step:g}; "
        f"largest recovered impulse [N s] below the first failure"
    )
    print(
        "| gap [m] | J* at T_min = "
        + f"{cfg.min_step_time_s:g} s | J* at T = "
        + f"{cfg.step_time_s:g} s | "
        + " | ".join(names)
        + " |"
    )
    print("|---" * (3 + len(names)) + "|")
    for i, gap in enumerate(gaps):
        cells = []
        for k in range(len(codes)):
            row = ok[k, i]
            first_fail = np.argmax(~row) if not row.all() else len(row)
            cells.append(f"{impulses[first_fail - 1]:g}" if first_fail > 0 else "-")
        print(
            f"| {gap:g} | {bound(cfg.min_step_time_s)[i]:.1f} | "
            f"{bound(cfg.step_time_s)[i]:.1f} | " + " | ".join(cells) + " |"
        )


if __name__ == "__main__":
    main()
