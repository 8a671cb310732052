"""Terminal adapters for the core: a tqdm progress bar behind `core.progress.Progress`, warnings on stderr."""
from __future__ import annotations

import sys
from contextlib import contextmanager

from core.progress import Progress

# A bar appears only for work that has run for longer than this (seconds), and only on a terminal.
BAR_DELAY_S = 1.0


@contextmanager
def terminal_progress(quiet: bool = False):
    """Yield a `Progress` that draws a tqdm bar on stderr (when it is a terminal) and prints warnings. tqdm is
    imported only when a bar is drawn (20 ms of start-up otherwise)."""
    state = {"bar": None, "label": None}
    show = sys.stderr.isatty() and not quiet

    def on_update(done: int, total: int | None, label: str) -> None:
        if not show:
            return
        bar = state["bar"]
        if bar is None or label != state["label"]:
            from tqdm import tqdm

            if bar is not None:
                bar.close()
            bar = tqdm(total=total, desc=label or None, unit="", leave=False, delay=BAR_DELAY_S, file=sys.stderr,
                       dynamic_ncols=True)
            state["bar"], state["label"] = bar, label
        if total is not None and bar.total != total:
            bar.total = total
        bar.update(done - bar.n)

    def on_warning(text: str) -> None:
        if state["bar"] is not None:
            state["bar"].write(f"georig: warning: {text}", file=sys.stderr)
        else:
            print(f"georig: warning: {text}", file=sys.stderr)

    progress = Progress(on_update=on_update, on_warning=on_warning)
    try:
        yield progress
    finally:
        if state["bar"] is not None:
            state["bar"].close()


def summary(text: str) -> None:
    """The one-line summary every command prints last."""
    print(text, flush=True)


def report(result) -> None:
    """A workflow's result (`core.workflows.base.WorkflowResult`): its lines, then its one-line summary."""
    for line in result.lines:
        print(line)
    summary(result.summary)


def report_json(result, document: dict) -> None:
    """`--json`: the document on stdout, the one-line summary on stderr."""
    from core.fileio import to_json_text

    sys.stdout.write(to_json_text(document))
    sys.stdout.flush()
    print(result.summary, file=sys.stderr)
