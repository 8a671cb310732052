"""The project's data: plain Python dataclasses, with change notifications for whoever shows them.

A `Project` has one section per workflow step. Paths are absolute in memory (`io` makes them relative to the
project file when saving). Marks are distorted pixel coordinates, origin at the centre of the top-left pixel
(CONVENTIONS.md). Views (`Project.subscribe`) are told which part changed by a topic string:
`"marks"`, `"calibration.excluded_views"`, `"<section>.<field>"` for a setting, or `"project"` for everything.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Callable

from core.records.marks import Mark
from core.timing import DEFAULT_TIME_SOURCE

Listener = Callable[[str], None]

GNSS_TIME_SCALES = (None, "gpst", "utc")
CAMERA_MODELS = ("pinhole", "fisheye", "auto")


@dataclass
class CalibrationSetup:
    """Intrinsic calibration: board sources (videos, images, folders), the board, and the user's exclusions.

    `excluded_views` holds the `source` names of views the user excluded from the solve (calibration JSON
    `frames[].source`). `result` is the calibration JSON the panel saves to / loads from. `camera` is the rig
    camera it calibrates: saving links `result` to that camera in the rig file.
    """

    sources: list[Path] = field(default_factory=list)
    board_cols: int = 9
    board_rows: int = 6
    square_m: float = 0.025
    model: str = "pinhole"
    excluded_views: list[str] = field(default_factory=list)
    result: Path | None = None
    camera: str = ""


@dataclass
class ControlPointSetup:
    """Exterior orientation from control points: the calibration, the GCP file and CRS, images and marks.

    `check_ids` are the GCPs with the *check* role: marked and measured, never used to solve a pose or the rig,
    so the accuracy report assesses them independently. Every other GCP is a control point.
    """

    calibration: Path | None = None
    gcps: Path | None = None
    crs: str = ""
    gcp_datum: str = ""   # vertical datum of the GCP file's heights: "" (ellipsoidal), "egm96", "egm2008"
    images: list[Path] = field(default_factory=list)
    marks: list[Mark] = field(default_factory=list)
    check_ids: list[str] = field(default_factory=list)


@dataclass
class TrajectorySetup:
    """The GNSS trajectory file, and its time scale when the file does not say (`gpst` or `utc`)."""

    path: Path | None = None
    gnss_time: str | None = None


@dataclass
class ExportSetup:
    """What the export wizard runs: the videos, the rig camera, time source, rate and range, CRS, outputs."""

    videos: list[Path] = field(default_factory=list)
    camera: str = ""
    time_source: str = DEFAULT_TIME_SOURCE   # core.timing: the clip's telemetry clock where it has one
    time_offset_s: float = 0.0
    time_offset_auto: bool = False  # estimate each clip's offset from its own telemetry (core.sync)
    time_zone: str = ""             # of file-name times (TeslaCam names are local time), e.g. America/New_York
    still_interval_s: float = 0.0   # folders of stills timed by hand (manual): s between images; 0: not given
    fps: float = 5.0
    start: str = ""   # ISO 8601 UTC, empty for the start of the video
    end: str = ""     # ISO 8601 UTC, empty for the end of the video
    crs: str = ""     # empty: the UTM zone of the trajectory
    undistort: bool = False
    sidecars: bool = True
    jpeg_quality: int = 95
    output_dir: Path | None = None
    overwrite: bool = False
    scheduler: str = ""  # empty: export in the app's process; "local" or "tcp://HOST:PORT": on Dask


SECTION_TYPES = {"calibration": CalibrationSetup, "control_points": ControlPointSetup,
                 "trajectory": TrajectorySetup, "export": ExportSetup}


@dataclass
class Project:
    """Everything a user sets up in Georig. `path` is the project file (None until saved)."""

    name: str = "Untitled"
    path: Path | None = None
    calibration: CalibrationSetup = field(default_factory=CalibrationSetup)
    control_points: ControlPointSetup = field(default_factory=ControlPointSetup)
    trajectory: TrajectorySetup = field(default_factory=TrajectorySetup)
    rig: Path | None = None
    export: ExportSetup = field(default_factory=ExportSetup)
    _listeners: list[Listener] = field(default_factory=list, repr=False, compare=False)

    # --- change notification ----------------------------------------------------------------------------
    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def unsubscribe(self, listener: Listener) -> None:
        if listener in self._listeners:
            self._listeners.remove(listener)

    def notify(self, topic: str) -> None:
        for listener in list(self._listeners):
            listener(topic)

    # --- settings -----------------------------------------------------------------------------------------
    def section(self, name: str):
        if name not in SECTION_TYPES:
            raise KeyError(f"no project section {name!r}")
        return getattr(self, name)

    def get_setting(self, section: str, name: str):
        target = self.section(section)
        if name not in {f.name for f in fields(target)}:
            raise KeyError(f"no setting {section}.{name}")
        return getattr(target, name)

    def set_setting(self, section: str, name: str, value) -> None:
        self.get_setting(section, name)  # raises KeyError for an unknown setting
        setattr(self.section(section), name, value)
        self.notify(f"{section}.{name}")

    # --- marks --------------------------------------------------------------------------------------------
    def marks_in(self, image: str) -> list[Mark]:
        return [m for m in self.control_points.marks if m.image == image]

    def find_mark(self, image: str, point_id: str) -> Mark | None:
        for mark in self.control_points.marks:
            if mark.image == image and mark.point_id == point_id:
                return mark
        return None

    def put_mark(self, mark: Mark) -> None:
        """Place a mark, replacing the one of the same GCP in the same image."""
        marks = self.control_points.marks
        for index, existing in enumerate(marks):
            if existing.image == mark.image and existing.point_id == mark.point_id:
                marks[index] = mark
                break
        else:
            marks.append(mark)
        self.notify("marks")

    def remove_mark(self, image: str, point_id: str) -> Mark | None:
        mark = self.find_mark(image, point_id)
        if mark is not None:
            self.control_points.marks.remove(mark)
            self.notify("marks")
        return mark

    # --- calibration exclusions ---------------------------------------------------------------------------
    def set_view_excluded(self, source: str, excluded: bool) -> None:
        views = self.calibration.excluded_views
        if excluded and source not in views:
            views.append(source)
            views.sort()
        elif not excluded and source in views:
            views.remove(source)
        else:
            return
        self.notify("calibration.excluded_views")
