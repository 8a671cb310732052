"""Synthetic drives past surveyed points, rendered once per session (small: CSV files only, no images)."""
from __future__ import annotations

import pytest

from core.camera import CameraModel
from core.measure import measure_points, read_frame_table, read_marks_csv
from core.synthetic.measure_drive import DriveSpec, simulate_drive

# A left-looking pillar camera passing points 6-10 m beside the road, marked at 10-20 m range; PPK-grade GNSS,
# sub-pixel marks, a solved rig (lever 2 mm, boresight 0.01 deg): the "done when" configuration.
CLOSE_RANGE = dict(side="left", boresight_deg=(-45.0, -5.0, 0.0), lateral_m=(6.0, 10.0), max_rays=8,
                   sigma_h_m=0.004, sigma_v_m=0.01, sigma_mark_px=0.3, sigma_attitude_deg=0.01,
                   sigma_time_s=0.001, sigma_lever_m=(0.002, 0.002, 0.002), sigma_boresight_deg=(0.01, 0.01, 0.01))


def _measure(drive):
    frames = read_frame_table(drive.frames_csv)
    return measure_points(read_marks_csv(drive.marks_csv), frames, CameraModel.load(drive.calib_json), drive.model)


@pytest.fixture(scope="session")
def close_range(tmp_path_factory):
    """(drive, measured points): 12 points, one drive."""
    drive = simulate_drive(tmp_path_factory.mktemp("close_range"), DriveSpec(seed=7, n_points=12, **CLOSE_RANGE))
    return drive, _measure(drive)


@pytest.fixture(scope="session")
def many_drives(tmp_path_factory):
    """[(drive, points)] for 60 independent drives of 2 points each (default front camera, all error sources):
    the errors shared inside a drive (clock, lever arm, boresight, GNSS drift) are drawn anew for each, so the
    NEES of the 120 points are close to independent samples."""
    base = tmp_path_factory.mktemp("many")
    out = []
    for seed in range(60):
        drive = simulate_drive(base / f"d{seed}", DriveSpec(seed=1000 + seed, n_points=2))
        out.append((drive, _measure(drive)))
    return out


@pytest.fixture(scope="session")
def bad_mark_drive(tmp_path_factory):
    drive = simulate_drive(tmp_path_factory.mktemp("bad_mark"), DriveSpec(seed=11, n_points=3, bad_mark_px=30.0))
    return drive, _measure(drive)
