"""`georig gui [PROJECT] [--demo] [--screenshots DIR]`: the desktop app."""
from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser("gui", help="open the desktop app")
    parser.add_argument("project", nargs="?", help="a *.georig.json project to open")
    parser.add_argument("--demo", action="store_true", help="open the demo project (built on the fly)")
    parser.add_argument("--screenshots", metavar="DIR",
                        help="render every panel to DIR/<panel>.png and exit (works offscreen)")
    parser.set_defaults(run=run, outputs={"screenshots": "folder"})


def run(args) -> int:
    from app.main import run_gui  # Qt is imported only here

    return run_gui(project=args.project, demo=args.demo, screenshots=args.screenshots)
