"""`gaitlab terrain`: draw a layout of a spec or a named terrain kind."""

import argparse


def run(args: argparse.Namespace) -> None:
    """Check --out (an image name in an existing folder) before building the layout, then draw
    it."""
    from gaitlab.analysis import terrain_figure
    from gaitlab.cli import outputs

    out = outputs.file("--out", args.out, outputs.image_suffixes())
    layout = terrain_figure.load_layout(
        args.spec_or_name, seed=args.seed, gap_width_m=args.gap_width_m
    )
    x, y, yaw = args.support
    title = f"{args.spec_or_name} (seed {args.seed}): {args.swing} foot swings"
    terrain_figure.render(
        layout,
        out,
        title=title,
        support_xy_m=(x, y),
        support_yaw_rad=yaw,
        swing_is_left=args.swing == "left",
    )
    print(f"wrote {out}")
