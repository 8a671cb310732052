"""Who runs an export's two units of work (plan a clip, export a clip): this process, or a cluster.

A `ClipRunner` has two methods, called by `core.export.engine.export_frames`:
- `plan(requests, options, interpolator, progress)`: one `PlannedClip` or `ClipFailure` per request, in order;
- `export(jobs, progress, on_clip_done)`: runs `core.export.worker.export_clip` on each `(index, ClipJob)` and
  calls `on_clip_done(index, ClipOutcome | ClipFailure)` in this process as each finishes (any order); it
  advances `progress` by the clip's frames and raises `Cancelled` when the progress token is set.

`InProcessRunner` is the export as it has always run: in order, the first error stops the export.
`core.export.distributed.DaskRunner` runs the same functions on Dask workers.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

from core.export.plan import ClipJob
from core.export.planning import ClipRequest, PlannedClip, PlanOptions, plan_one_clip
from core.export.worker import ClipOutcome, export_clip
from core.georef.interpolate import TrajectoryInterpolator
from core.progress import Progress


@dataclass(frozen=True)
class ClipFailure:
    """A clip that could not be planned or exported (cluster runs: the others go on); `message` is one line."""

    video: str
    camera: str
    message: str

    def as_dict(self) -> dict:
        return dict(self.__dict__)


ClipDone = Callable[[int, "ClipOutcome | ClipFailure"], None]


class ClipRunner(Protocol):
    def plan(self, requests: list[ClipRequest], options: PlanOptions, interpolator: TrajectoryInterpolator,
             progress: Progress) -> list[PlannedClip | ClipFailure]: ...

    def export(self, jobs: list[tuple[int, ClipJob]], progress: Progress, on_clip_done: ClipDone) -> None: ...


class InProcessRunner:
    """Plan and export every clip in this process, in order; an error stops the export."""

    def plan(self, requests, options, interpolator, progress):
        planned = []
        for request in requests:
            planned.append(plan_one_clip(request, options, interpolator, progress))
            progress.advance()
        return planned

    def export(self, jobs, progress, on_clip_done):
        for index, job in jobs:
            on_clip_done(index, export_clip(job, progress))
