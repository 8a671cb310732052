"""One rendered drive past checker targets (core.synthetic.targets), exported at 6 fps with the real export, for
the whole session: 5 s at 36 fps, 640x480, 8 targets on the ground and on posts, one twin, occluding panels."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from core.camera import CameraModel
from core.marks.propagate import Seed
from core.measure.frames import FrameTable, read_frame_table
from core.synthetic.targets import TargetDrive, write_target_drive

CLICK_SIGMA_PX = 0.7   # how far from the corner a person clicks the seed


@dataclass
class ExportedDrive:
    drive: TargetDrive
    frames_csv: Path
    table: FrameTable
    camera: CameraModel
    seeds: list[Seed]
    seeds_csv: Path

    @property
    def frame_index_of(self) -> dict[str, int]:
        return {f.image: f.frame_index for f in self.table.frames}

    @property
    def points_world(self) -> dict[str, np.ndarray]:
        return {t.id: t.position for t in self.drive.scene.targets}


def _export(drive: TargetDrive, outdir: Path, time_offset_s: float = 0.0) -> Path:
    from core.export.engine import export_frames
    from core.rig import Rig
    from core.trajectory.reader import read_trajectory

    export_frames([drive.video], read_trajectory(drive.trajectory_pos), Rig.load(drive.rig_json), outdir, fps=6.0,
                  time_offset_s=time_offset_s)
    return outdir / "frames.csv"


def seeds_from_truth(drive: TargetDrive, table: FrameTable, seed: int = 1) -> list[Seed]:
    """One seed per target: in the middle of the exported frames where it is visible, clicked with noise."""
    rng = np.random.default_rng(seed)
    seeds = []
    for target in drive.scene.targets:
        visible = [f for f in table.frames if drive.truth_marks(f.frame_index)[target.id][1]]
        if not visible:
            continue
        frame = visible[len(visible) // 2]
        uv = drive.truth_marks(frame.frame_index)[target.id][0] + rng.normal(0.0, CLICK_SIGMA_PX, 2)
        seeds.append(Seed(frame.image, target.id, float(uv[0]), float(uv[1])))
    return seeds


@pytest.fixture(scope="session")
def target_drive(tmp_path_factory) -> TargetDrive:
    return write_target_drive(tmp_path_factory.mktemp("target_drive"), duration_s=5.0, fps=36.0,
                              video_size=(640, 480), n_targets=8)


def _exported(drive: TargetDrive, outdir: Path, time_offset_s: float = 0.0) -> ExportedDrive:
    frames_csv = _export(drive, outdir, time_offset_s)
    table = read_frame_table(frames_csv)
    seeds = seeds_from_truth(drive, table)
    lines = ["image,id,u,v"] + [f"{s.image},{s.point_id},{s.u:.2f},{s.v:.2f}" for s in seeds]
    seeds_csv = outdir.parent / f"seeds_{outdir.name}.csv"
    seeds_csv.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return ExportedDrive(drive, frames_csv, table, CameraModel.load(drive.calibration), seeds, seeds_csv)


@pytest.fixture(scope="session")
def exported(target_drive, tmp_path_factory) -> ExportedDrive:
    return _exported(target_drive, tmp_path_factory.mktemp("export") / "frames")


@pytest.fixture(scope="session")
def exported_late_clock(target_drive, tmp_path_factory) -> ExportedDrive:
    """The same clip exported with a clock 40 ms late: every pose 40 cm along the track (the prediction's error)."""
    return _exported(target_drive, tmp_path_factory.mktemp("export_late") / "frames", time_offset_s=0.04)


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)
