"""Synthetic trajectories with known truth for the trajectory tests (small: a few hundred epochs)."""
from __future__ import annotations

import calendar

import numpy as np
import pytest

from core.synthetic.drive import make_drive
from core.trajectory.model import Quality, Trajectory


def straight_drive(start_utc: float, n: int = 100, rate_hz: float = 5.0, speed_mps: float = 10.0,
                   heading_deg: float = 30.0) -> Trajectory:
    """`n` epochs from `start_utc` of the drive model's straight drive (`core.synthetic.drive`) up a 2 % grade,
    with sigmas that vary and a FIX/FLOAT/SINGLE mix."""
    drive = make_drive("straight", duration_s=(n - 1) / rate_hz, speed_mps=speed_mps, heading_deg=heading_deg,
                       grade_percent=2.0, start_utc=start_utc, margin_s=0.0, gcp_spacing_m=None)
    t = start_utc + np.arange(n) / rate_hz
    lat, lon, _, _ = drive.at(t)
    height = drive.truth_at(t).antenna[:, 2]
    quality = np.full(n, int(Quality.FIX))
    quality[n // 3: n // 2] = int(Quality.FLOAT)
    quality[-5:] = int(Quality.SINGLE)
    sigma_h = 0.01 + 0.001 * (np.arange(n) % 7)
    sigma_v = 2.0 * sigma_h
    return Trajectory(t, lat, lon, height, quality, sigma_h, sigma_v)


@pytest.fixture(scope="session")
def drive_2024() -> Trajectory:
    """100 epochs at 5 Hz on 2024-06-01 (GPST - UTC = 18 s)."""
    return straight_drive(calendar.timegm((2024, 6, 1, 12, 0, 0)) + 0.2)
