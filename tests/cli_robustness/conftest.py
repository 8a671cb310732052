"""Session data for the careless-user suite (issue 13): one small synthetic survey that every command accepts,
built once, and helpers that run the real `georig` entry point and check what a user sees.

The survey: a 6 s turn drive (core.synthetic.drive) rendered at 160x120, its GPST .pos, rig and calibration,
exported once at 5 fps (frames.csv); marks are the true GCPs projected into the exported frames with the
calibration (so pnp, measure, rig solve and accuracy all have work to do). Every test copies what it damages.
"""
from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

SMALL_VIDEO = (160, 120)


@dataclass
class Survey:
    folder: Path
    video: Path
    pos: Path
    rig: Path
    calib: Path
    gcps: Path
    frames: Path
    marks: Path
    points: Path
    export_dir: Path

    def copy_to(self, target: Path) -> "Survey":
        """A private copy (same names) for a test that damages or writes beside its inputs."""
        shutil.copytree(self.folder, target, copy_function=shutil.copy2)
        return Survey(**{k: target / Path(v).relative_to(self.folder) for k, v in self.__dict__.items()
                         if k != "folder"}, folder=target)


@dataclass
class Run:
    status: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.strip()]


def georig(*argv) -> Run:
    """`georig ARGV` in this process (the real entry point), with its stdout and stderr."""
    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([str(a) for a in argv])
    return Run(status, out.getvalue(), err.getvalue())


def assert_one_line_error(run: Run, *needles: str) -> str:
    """Exit 2, exactly one stderr line, `georig: error:`, every needle in it, no traceback."""
    assert run.status == 2, (run.status, run.err)
    assert "Traceback" not in run.err, run.err
    assert len(run.err_lines) == 1, run.err
    line = run.err_lines[0]
    assert line.startswith("georig: error:"), line
    for needle in needles:
        assert str(needle) in line, (needle, line)
    return line


def tree_state(folder: Path) -> dict[str, str]:
    """Every file below `folder` (hidden ones too) with the hash of its bytes: 'as it was' is equality of this."""
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _project_marks(frames_csv: Path, calib: Path, gcps_csv: Path, target: Path) -> None:
    """Marks of the true GCPs in the exported frames: each GCP projected with the frame's pose."""
    from core.camera import CameraModel
    from core.geo.rotations import R_world_camera_from_opk
    from core.records.marks import Mark, write_marks

    camera = CameraModel.load(calib)
    with open(gcps_csv, newline="") as handle:
        gcps = {row["id"]: np.array([float(row["easting"]), float(row["northing"]), float(row["height"])])
                for row in csv.DictReader(handle)}
    marks = []
    with open(frames_csv, newline="") as handle:
        for row in csv.DictReader(handle):
            R_world_camera = R_world_camera_from_opk(float(row["omega_deg"]), float(row["phi_deg"]), float(row["kappa_deg"]))
            C = np.array([float(row["easting"]), float(row["northing"]), float(row["height_m"])])
            ids = list(gcps)
            uv = camera.project_world(np.array([gcps[i] for i in ids]), R_world_camera.T, C)
            width, height = camera.image_size
            inside = [Mark(row["image"], i, float(u), float(v)) for i, (u, v) in zip(ids, uv)
                      if np.isfinite(u) and 5 < u < width - 5 and 5 < v < height - 5
                      and np.linalg.norm(gcps[i] - C) < 40.0]
            if len(inside) >= 4:
                marks.extend(inside)
    write_marks(target, marks)


@pytest.fixture(scope="session")
def survey(tmp_path_factory) -> Survey:
    from core.synthetic.drive import make_drive, write_drive_dataset

    folder = tmp_path_factory.mktemp("careless") / "survey"
    truth = make_drive("turn", duration_s=6.0, speed_mps=8.0, turn_duration_s=4.0, gcp_spacing_m=6.0)
    paths = write_drive_dataset(folder, truth, video_size=SMALL_VIDEO, fps=15.0)
    export_dir = folder / "export"
    run = georig("export", paths.videos["front"], "--trajectory", paths.trajectory_pos, "--rig", paths.rig_json,
                 "--fps", "5", "-o", export_dir)
    assert run.status == 0, run.err
    frames = folder / "frames.csv"
    shutil.copy2(export_dir / "frames.csv", frames)
    marks = folder / "marks.csv"
    _project_marks(frames, paths.calibrations["front"], paths.gcps_csv, marks)
    points = folder / "points.csv"
    run = georig("measure", "--frames", frames, "--calib", paths.calibrations["front"], "--marks", marks,
                 "-o", points)
    assert run.status == 0, run.err
    shutil.rmtree(export_dir)  # the survey folder holds inputs only; tests export into folders of their own
    return Survey(folder=folder, video=paths.videos["front"], pos=paths.trajectory_pos, rig=paths.rig_json,
                  calib=paths.calibrations["front"], gcps=paths.gcps_csv, frames=frames, marks=marks,
                  points=points, export_dir=export_dir)


@pytest.fixture
def own_survey(survey, tmp_path) -> Survey:
    """A private copy of the survey for tests that damage files or write beside them."""
    return survey.copy_to(tmp_path / "survey")
