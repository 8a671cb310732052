"""Session fixtures: synthetic Tesla drives with known truth (`core.tesla.synthetic`), written once."""
from __future__ import annotations

from pathlib import Path

import pytest

from core.tesla.synthetic import STRAIGHT_DRIVE, SyntheticDrive, make_drive


@pytest.fixture(scope="session")
def tesla_data(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("tesla")


@pytest.fixture(scope="session")
def drive(tesla_data) -> SyntheticDrive:
    """30 s, ~36 fps VFR, speed 9-14 m/s, one turn, car GPS at 1 Hz with metre noise, PPK at 5 Hz."""
    return make_drive(tesla_data, "2026-05-01_10-00-00-front.mp4", seed=7)


@pytest.fixture(scope="session")
def straight_drive(tesla_data) -> SyntheticDrive:
    """Constant 12 m/s on a straight line: the offset is not observable from the dynamics."""
    return make_drive(tesla_data, "straight-front.mp4", seed=11, drive=STRAIGHT_DRIVE)
