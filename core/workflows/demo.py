"""`demo`: build the embedded demo survey (synthetic, known truth) and run calibrate -> pnp -> rig -> export."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for


@dataclass(frozen=True)
class DemoOptions:
    outdir: Path                    # folder for the demo's inputs and outputs (files in it are replaced)


@dataclass
class DemoResult(WorkflowResult):
    report: object = None           # `core.demo.DemoReport`


def run_demo_workflow(options: DemoOptions, progress: Progress | None = None,
                      cancel: CancelToken | None = None) -> DemoResult:
    from core.demo import run_demo

    progress = progress_for(progress, cancel)
    started = time.monotonic()
    report = run_demo(options.outdir, progress=progress)
    line = (f"demo done in {time.monotonic() - started:.0f} s: {report.frames_exported} geotagged JPEGs in "
            f"{report.export_dir}, camera centres within {report.export_h_error_m * 100:.1f} cm (h) / "
            f"{report.export_v_error_m * 100:.1f} cm (v) of the truth")
    return DemoResult(lines=list(report.lines()), summary=line, warnings=list(progress.warnings), report=report)
