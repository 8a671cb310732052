"""Control points with orthometric heights in the app: the import dialog asks the heights' datum, the poses stay
on the trajectory's ellipsoidal heights, and the project file keeps the choice."""
from __future__ import annotations

import numpy as np
import pytest

from app_waits import wait_for_jobs
from core.geo.crs import ProjectedCRS
from core.geo.geoid import EGM96, to_datum
from core.pose.gcps import read_gcps
from core.project.io import load_project, save_project


def _orthometric_copy(gcps_csv, crs, target):
    """The demo's GCP file with each height H = h - N (EGM96 at the point)."""
    points = read_gcps(gcps_csv, crs).points
    projection = ProjectedCRS(crs)
    lines = ["id,easting,northing,height"]
    for point_id, (e, n, h) in points.items():
        lat, lon = projection.to_geographic(e, n)
        lines.append(f"{point_id},{e:.4f},{n:.4f},{float(to_datum(EGM96, lat, lon, h)):.4f}")
    target.write_text("\n".join(lines) + "\n")
    return target


def _centres(panel):
    return {name: np.array(state.pose.position) for name, state in panel.book.images.items() if state.pose}


def test_orthometric_gcps_chosen_in_the_dialog_keep_the_poses(window, qtbot, small_demo, tmp_path):
    panel = window.panel("control_points")
    before = _centres(panel)
    assert len(before) >= 4
    egm96_csv = _orthometric_copy(small_demo.gcps_csv, small_demo.crs, tmp_path / "gcps_egm96.csv")

    def choose(datum):
        panel.import_gcps(egm96_csv)
        picker = panel.crs_picker
        assert picker.heights.currentData() == window.context.project.control_points.gcp_datum
        picker.select_code(small_demo.crs)
        picker.heights.setCurrentIndex(picker.heights.findData(datum))
        picker.accept()
        wait_for_jobs(qtbot, window)

    choose("")   # taken as ellipsoidal: every camera centre rises by -N = 34 m
    wrong = _centres(panel)
    assert np.median([wrong[k][2] - before[k][2] for k in before]) == pytest.approx(34.4, abs=0.3)
    choose("egm96")
    after = _centres(panel)
    assert window.context.project.control_points.gcp_datum == "egm96"
    assert max(np.linalg.norm(after[k] - before[k]) for k in before) < 0.01   # metres
    path = save_project(window.context.project, tmp_path / "saved.georig.json")
    assert load_project(path).control_points.gcp_datum == "egm96"
