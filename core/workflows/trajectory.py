"""`trajectory`: read a GNSS trajectory (any supported format), summarise it, optionally write its epochs."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.numbers import signed
from core.progress import CancelToken, Progress
from core.workflows.base import WorkflowResult, progress_for

SUMMARY_FORMAT = "georig-trajectory-summary"


@dataclass(frozen=True)
class TrajectoryOptions:
    file: Path
    gnss_time: str | None = None
    min_quality: str | None = None
    max_gap_s: float = 1.0          # longer intervals are reported as gaps
    csv: Path | None = None         # write the epochs here (a Tesla clip's track: every telemetry field too)
    attitude: bool = False          # a clip with its own telemetry: its clocks and orientation vs the heading


@dataclass
class TrajectoryWorkflowResult(WorkflowResult):
    trajectory: object = None       # `core.trajectory.model.Trajectory`
    report: object = None           # `core.trajectory.summary.TrajectorySummary`

    def document(self, csv: Path | None = None) -> dict:
        document = {**self.report.to_dict(), "source_format": self.report.format, "format": SUMMARY_FORMAT,
                    "version": 1}
        if csv:
            document["csv"] = str(csv)
        return document


def write_epochs_csv(trajectory, path) -> None:
    """The clean epochs CSV; for a Tesla clip's own track, every telemetry field of every frame as well."""
    from core.tesla.telemetry import TESLA_SEI_FORMAT, write_telemetry_csv
    from core.trajectory.summary import write_trajectory_csv

    if trajectory.format == TESLA_SEI_FORMAT:
        write_telemetry_csv(trajectory, path)
    else:
        write_trajectory_csv(trajectory, path)


NO_ORIENTATION_TEXT = "attitude    none: the telemetry has no orientation (GPMF CORI, CAMM angle_axis)"


def camera_report(path, trajectory, require_orientation: bool = True) -> str:
    """The clip's clocks (telemetry, container, mtime) and its orientation against `trajectory`'s heading.
    A clip without orientation is a `GeorigInputError` when `require_orientation`, else one line saying so."""
    from core.errors import GeorigInputError
    from core.telemetry.attitude import attitude_prior, compare_with_trajectory
    from core.telemetry.reader import read_camera_telemetry
    from core.timing.frame_times import clip_start_utc
    from core.timing.utc import iso_utc_ms
    from core.video.reader import probe

    timing = clip_start_utc(probe(path), "telemetry")
    lines = [f"clock       {timing.source} {iso_utc_ms(timing.start_utc)} (+-{timing.clock_sigma_s * 1000:.0f} ms); "
             + ", ".join(f"{name} {signed(start - timing.start_utc, 1)} s" for name, start in timing.others.items())]
    prior = attitude_prior(read_camera_telemetry(path))
    if prior is None and not require_orientation:
        return "\n".join(lines + [NO_ORIENTATION_TEXT])
    if prior is None:
        raise GeorigInputError("--attitude: the telemetry has no orientation (GPMF CORI, CAMM angle_axis)", path)
    attitude = compare_with_trajectory(prior, timing.start_utc, trajectory)
    lines.append(attitude.text() if attitude else f"attitude    {prior.source}: the vehicle does not move in the "
                                                   "trajectory: nothing to compare with")
    return "\n".join(lines)


def run_trajectory(options: TrajectoryOptions, progress: Progress | None = None,
                   cancel: CancelToken | None = None) -> TrajectoryWorkflowResult:
    from core.errors import GeorigInputError
    from core.trajectory_input import read_trajectory
    from core.trajectory.summary import summarize

    progress = progress_for(progress, cancel)
    if not options.max_gap_s > 0:
        raise GeorigInputError(f"--max-gap must be a positive number of seconds, not {options.max_gap_s}")
    trajectory = read_trajectory(options.file, gnss_time=options.gnss_time, min_quality=options.min_quality,
                                 progress=progress)
    report = summarize(trajectory, max_gap_s=options.max_gap_s)
    lines = [report.text()]
    if options.attitude:
        lines.append(camera_report(options.file, trajectory))
    if options.csv:
        write_epochs_csv(trajectory, options.csv)
    gaps = "gap" if len(report.gaps) == 1 else "gaps"
    line = (f"trajectory: {report.epochs} epochs ({report.format}, {report.time_scale}) "
            f"{report.start_utc} .. {report.end_utc}, {len(report.gaps)} {gaps} > {options.max_gap_s:g} s"
            + (f", CSV written to {options.csv}" if options.csv else ""))
    return TrajectoryWorkflowResult(lines=lines, summary=line, warnings=list(trajectory.warnings),
                                    trajectory=trajectory, report=report)
