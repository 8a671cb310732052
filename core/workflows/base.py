"""What every workflow returns, and how it gets its progress reporter and cancel token."""
from __future__ import annotations

from dataclasses import dataclass, field

from core.progress import CancelToken, Progress


@dataclass
class WorkflowResult:
    """`lines`: the report, one line each (what a terminal prints before the summary); `summary`: the one line
    every command prints last; `warnings`: what the run warned about (also sent to the progress reporter)."""

    lines: list[str] = field(default_factory=list)
    summary: str = ""
    warnings: list[str] = field(default_factory=list)

    def text(self) -> str:
        """The report and the summary as one text (a dialog's message)."""
        return "\n".join([*self.lines, self.summary]).strip()


def progress_for(progress: Progress | None, cancel: CancelToken | None) -> Progress:
    """The caller's progress (or a silent one), watching `cancel` when one is given."""
    progress = progress if progress is not None else Progress()
    if cancel is not None:
        progress.token = cancel
    return progress
