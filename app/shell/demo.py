"""The demo project: the synthetic survey of `core.demo` (a board video, a drive past surveyed points, marks in
exported frames), built once and cached (`~/.cache/georig/demo`, or `GEORIG_DEMO_DIR`), opened as a project.
"""
from __future__ import annotations

import os
from pathlib import Path

from core.errors import GeorigInputError
from core.progress import Progress, ensure_progress
from core.project import Project, save_project

PROJECT_NAME = "demo.georig.json"
MARK_FRAME_STEP = 4        # without marks: every 4th exported frame ...
MAX_UNMARKED_FRAMES = 8    # ... up to 8 of them, for the user to click


def demo_cache_dir() -> Path:
    folder = os.environ.get("GEORIG_DEMO_DIR")
    if folder:
        return Path(folder)
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "georig" / "demo"


def build_demo_project(folder: Path | None = None, progress: Progress | None = None) -> Project:
    """Build (or reuse) the demo data in `folder` and return the project over it, saved as `demo.georig.json`."""
    from core.demo import ensure_demo_dataset

    folder = Path(folder) if folder is not None else demo_cache_dir()
    progress = ensure_progress(progress)
    dataset = ensure_demo_dataset(folder, progress)
    return project_for_dataset(dataset, folder, progress=progress)


def project_for_dataset(dataset, folder: Path, export_fps: float = 5.0, progress: Progress | None = None) -> Project:
    """A project over a `core.demo.DemoDataset` (or anything with the same fields), saved in `folder`."""
    from app.models.control_points_data import marks_from_csv

    project = Project(name="Georig demo")
    cal = project.calibration
    cal.sources = [dataset.calibration_video]
    cal.board_cols, cal.board_rows = dataset.board_size
    cal.square_m = dataset.square_m
    cal.result = dataset.calibration_json
    cp = project.control_points
    cp.calibration = dataset.calibration_json
    cp.gcps = dataset.gcps_csv
    cp.crs = dataset.crs
    try:
        cp.marks = marks_from_csv(dataset.marks_csv)
    except GeorigInputError as exc:  # a demo without clicked marks still opens, with frames ready to click
        cp.marks = []
        ensure_progress(progress).warn(f"{exc.one_line()}: the demo's frames are ready to be clicked")
    marked = sorted({m.image for m in cp.marks})
    cp.images = ([dataset.export_nominal_dir / name for name in marked] if marked else
                 sorted(dataset.export_nominal_dir.glob("*.jpg"))[::MARK_FRAME_STEP][:MAX_UNMARKED_FRAMES])
    project.trajectory.path = dataset.trajectory_pos
    project.rig = dataset.rig_json
    ex = project.export
    ex.videos = [dataset.drive_video]
    ex.camera = dataset.camera
    ex.fps = export_fps
    ex.crs = dataset.crs
    ex.output_dir = Path(folder) / "export-gui"
    ex.overwrite = True
    save_project(project, Path(folder) / PROJECT_NAME)
    return project


def open_demo_in_background(window) -> None:
    """File > Open the demo project: build it off the GUI thread, then open it."""
    context = window.context

    def opened(project) -> None:
        window.open_project(project.path)

    context.jobs.start("Building the demo project", build_demo_project, None, key="demo", on_done=opened)
