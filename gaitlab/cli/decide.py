"""`gaitlab decide`: the footstep decisions of the paper's ditch scenario across push forces."""


def main(args) -> None:
    """Check every option, then print the table on stdout (the phases on stderr)."""
    from gaitlab.cli.progress import Phases
    from gaitlab.core import footstep
    from gaitlab.scenarios import ditch_decisions

    for s in args.strategies or []:
        footstep.strategy_from_name(s)
    ditch_decisions.check_forces(args.forces)
    scenario = ditch_decisions.DitchScenario(
        gap_width_m=args.gap_width,
        push_duration_s=args.push_duration,
        mass_kg=args.mass,
        time_to_liftoff_s=args.time_to_liftoff,
    )
    progress = Phases()
    n = len(args.strategies or footstep.STRATEGY_NAMES)
    progress(
        f"compiling and deciding {len(args.forces)} force{'s' * (len(args.forces) > 1)} x "
        f"{n} {'strategies' if n > 1 else 'strategy'}..."
    )
    rows = ditch_decisions.decision_table(args.forces, scenario, args.strategies)
    print(ditch_decisions.format_table(rows, scenario))
    progress.done()
