"""`georig demo OUTDIR`: build the embedded demo survey, run the workflow on it, print what it reached."""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo", help="build the demo survey (synthetic, known truth) and run calibrate -> pnp -> rig -> export")
    parser.add_argument("outdir", help="folder for the demo's inputs and outputs (files in it are replaced)")
    parser.set_defaults(run=run)


def run(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.demo import DemoOptions, run_demo_workflow

    with terminal_progress() as progress:
        result = run_demo_workflow(DemoOptions(outdir=args.outdir), progress)
    report(result)
    return 0
