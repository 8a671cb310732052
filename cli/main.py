"""`georig`: parse arguments, run one subcommand, turn errors into one line and exit status 2.

Each subcommand lives in `cli/commands/<name>.py` with `register(subparsers)`; heavy modules (OpenCV, PyAV,
pyproj, Qt) are imported only inside the function that runs the subcommand, so `georig --help` is instant.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import signal
import sys
import traceback
from pathlib import Path

# Order is the order in `georig --help`.
COMMAND_MODULES = ("demo", "calibrate", "trajectory", "sync", "export", "marks", "pnp", "rig", "measure",
                   "accuracy", "budget", "gui")


# Signals that end a run like Ctrl-C: cleanup runs (staging folders, temporaries), one line, exit 128 + n.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class OneLineParser(argparse.ArgumentParser):
    """argparse with its usage errors on one line (`georig: error: ...`, exit 2), like every other error."""

    def error(self, message: str):
        self.exit(2, f"georig: error: {self.prog}: {message} (see {self.prog} --help)\n")


class Stopped(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM/SIGHUP (SIGINT raises KeyboardInterrupt itself)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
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
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed on one line: the status, no exit
        return exc.code if isinstance(exc.code, int) else 2
    debug = getattr(args, "debug", False)
    from core.errors import Cancelled, GeorigError, GeorigInputError, describe_os_error
    try:
        with _signals_stop_the_run(enabled=not getattr(args, "default_signals", False)):
            check_number_options(args)
            check_command_paths(args)
            status = args.run(args)
    except GeorigInputError as exc:
        _fail(exc.one_line(), debug)
        return 2
    except Cancelled:
        print("georig: cancelled", file=sys.stderr)
        return 130
    except Stopped as exc:
        print(f"georig: stopped by {signal.Signals(exc.signum).name}; nothing half-written was left", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("georig: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    except GeorigError as exc:
        _fail(str(exc), debug)
        return 2
    except OSError as exc:
        # Any system error the core did not turn into a GeorigInputError: one line naming the file.
        names = [n for n in (getattr(exc, "filename", None), getattr(exc, "filename2", None)) if n]
        where = f"{' -> '.join(str(n) for n in names)}: " if names else ""
        _fail(f"{where}{describe_os_error(exc)}", debug)
        return 2
    except UnicodeError as exc:
        _fail(f"{_file_in_traceback(exc) or 'an input'}: not UTF-8 text ({exc.reason})", debug)
        return 2
    return int(status or 0)


@contextlib.contextmanager
def _signals_stop_the_run(enabled: bool = True):
    """SIGTERM and SIGHUP raise `Stopped` in the main thread, as SIGINT raises KeyboardInterrupt, so every
    `finally` and `except BaseException` cleanup runs. The previous handlers are restored afterwards.

    Not for a command that runs an event loop outside Python (`gui`, `set_defaults(default_signals=True)`): a
    Python handler would only run at its next event, so the system's default (end the process) is kept."""
    import threading

    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, _frame):
        raise Stopped(signum)

    previous = {}
    for signum in STOP_SIGNALS[1:]:
        try:
            previous[signum] = signal.signal(signum, stop)
        except (ValueError, OSError):
            pass
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _file_in_traceback(exc: BaseException) -> str | None:
    """The innermost `path` a reader was working on when a decoding error escaped it (a last resort: readers
    should raise GeorigInputError themselves)."""
    found = None
    tb = exc.__traceback__
    while tb is not None:
        value = tb.tb_frame.f_locals.get("path")
        if isinstance(value, (str, Path)):
            found = str(value)
        tb = tb.tb_next
    return found


def _option_name(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def check_number_options(args) -> None:
    """Every number given on the command line is finite (`--fps nan`, `--max-gap inf` are refused), and in the
    range its command declares with `parser.set_defaults(ranges={dest: "positive" | "not_negative" |
    (low, high)})`, checked by `core.checks`."""
    from core.checks import check_finite, check_range

    ranges = getattr(args, "ranges", None) or {}
    for dest, value in vars(args).items():
        if value is None or isinstance(value, bool):
            continue
        values = value if isinstance(value, (list, tuple)) else [value]
        for item in values:
            if isinstance(item, float) and not math.isfinite(item):
                check_finite(item, _option_name(dest))
            spec = ranges.get(dest)
            if spec is None or not isinstance(item, (int, float)):
                continue
            if spec == "positive":
                check_range(item, _option_name(dest), 0.0, low_open=True)
            elif spec == "not_negative":
                check_range(item, _option_name(dest), 0.0)
            else:
                check_range(item, _option_name(dest), *spec)


def check_command_paths(args) -> None:
    """Outputs refused before any work: an output that is an input, holds one, or cannot be written.

    A command lists its outputs with `parser.set_defaults(outputs={dest: "file" | "folder" | ("folder", names)})`
    (names: the files a report folder receives, or "module:NAME" of them); every other argument that names an
    existing path is an input
    (`NAME=PATH` values too), and so are the calibrations the `--rig` names.
    """
    from core.fileio.guards import Output, check_outputs

    kinds = getattr(args, "outputs", None) or {}
    outputs, inputs = [], []
    for dest, value in vars(args).items():
        if dest in ("run", "outputs", "ranges", "command", "default_signals") or value is None or \
                isinstance(value, bool):
            continue
        values = value if isinstance(value, (list, tuple)) else [value]
        if dest in kinds:
            kind, writes = (kinds[dest], None) if isinstance(kinds[dest], str) else kinds[dest]
            if isinstance(writes, str):  # "module:NAME", imported only now (`georig --help` stays instant)
                module, _, name = writes.partition(":")
                writes = getattr(importlib.import_module(module), name)
            outputs.extend(Output(Path(str(v)), kind, _option_name(dest), writes) for v in values)
            continue
        for item in values:
            if isinstance(item, str):
                inputs.extend(_existing_paths(item))
    if outputs and getattr(args, "rig", None):
        from core.rig import files_named_by

        inputs.extend(files_named_by(args.rig))  # the rig's calibrations are inputs too
    check_outputs(inputs, outputs)


def _existing_paths(text: str) -> list[Path]:
    candidates = [text] + ([text.partition("=")[2]] if "=" in text else [])
    found = []
    for candidate in candidates:
        try:
            if candidate and Path(candidate).exists():
                found.append(Path(candidate))
        except (OSError, ValueError):
            pass
    return found


def _fail(message: str, debug: bool) -> None:
    if debug:
        traceback.print_exc()
    print(f"georig: error: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
