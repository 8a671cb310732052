"""`georig`: parse arguments, run one subcommand, turn errors into one line and exit status 2.

Each subcommand lives in `cli/commands/<name>.py` with `register(subparsers)`; heavy modules (OpenCV, PyAV,
pyproj, Qt) are imported only inside the function that runs the subcommand, so `georig --help` is instant.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import traceback

# Order is the order in `georig --help`.
COMMAND_MODULES = ("demo", "calibrate", "trajectory", "sync", "export", "marks", "pnp", "rig", "measure",
                   "accuracy", "budget", "gui")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="georig", description="Calibration and georeferencing station for vehicle cameras.")
    parser.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"cli.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"cli.commands.{name}":
                raise
            continue  # a subcommand not built yet
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    from core.errors import Cancelled, GeorigError, GeorigInputError
    try:
        status = args.run(args)
    except GeorigInputError as exc:
        _fail(exc.one_line(), debug)
        return 2
    except Cancelled:
        print("georig: cancelled", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("georig: interrupted", file=sys.stderr)
        return 130
    except GeorigError as exc:
        _fail(str(exc), debug)
        return 2
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _fail(f"{where}{exc.strerror or exc}", debug)
        return 2
    return int(status or 0)


def _fail(message: str, debug: bool) -> None:
    if debug:
        traceback.print_exc()
    print(f"georig: error: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
