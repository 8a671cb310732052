"""Control points with orthometric heights: converted to ellipsoidal on reading, so a PnP (and everything after
it) is in the trajectory's heights and not 34 m off (issue 14: GCP heights datum-converted like check points).

The orthometric heights are made with the geoid grid the core ships (its accuracy is checked against NGA's test
points in tests/export/test_sfm_geoid.py); what is tested here is that every reader of surveyed points uses it."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cli.arguments import VERTICAL_DATUM_CHOICES
from cli.main import main
from core.accuracy import read_checkpoints_csv
from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.geo.geoid import EGM96, VERTICAL_DATUMS, to_datum
from core.pose.gcps import read_gcps
from core.pose.poses_io import read_poses
from core.records.marks import Mark, write_marks
from core.synthetic.scenes import make_scene
from core.synthetic.site import SITE

# N of EGM96 at the demo site (Columbus, Ohio), from NGA's calculator: -34.40 m (docs/CONVENTIONS.md).
N_COLUMBUS_M = -34.40


def _orthometric_rows(gcps: dict, crs: str, geographic: bool) -> list[str]:
    projection = ProjectedCRS(crs)
    rows = []
    for point_id, (e, n, h) in gcps.items():
        lat, lon = (float(v) for v in projection.to_geographic(e, n))
        H = float(to_datum(EGM96, lat, lon, h))
        rows.append(f"{point_id},{lat:.10f},{lon:.10f},{H:.4f}" if geographic else f"{point_id},{e:.4f},{n:.4f},{H:.4f}")
    return rows


def test_orthometric_heights_become_ellipsoidal_by_flag_or_column(tmp_path):
    path = tmp_path / "gcps_egm96.csv"
    path.write_text("id,easting,northing,height\nA,330000.0,4430000.0,190.0\n")
    assert read_gcps(path, SITE.crs).points["A"][2] == pytest.approx(190.0)        # ellipsoidal: as given
    h = read_gcps(path, SITE.crs, height_datum="egm96").points["A"][2]
    assert h == pytest.approx(190.0 + N_COLUMBUS_M, abs=0.1)
    column = tmp_path / "mixed.csv"
    column.write_text("id,lat,lon,height,vertical_datum\nA,40.0011,-83.0154,190.0,egm96\nB,40.0011,-83.0154,190.0,"
                      "ellipsoid\nC,40.0011,-83.0154,190.0,\n")
    points = read_gcps(column, height_datum="egm96").points   # C has no datum of its own: the file's
    assert points["A"][2] == pytest.approx(190.0 + N_COLUMBUS_M, abs=0.05)
    assert points["B"][2] == pytest.approx(190.0)
    assert points["C"][2] == pytest.approx(points["A"][2])
    truth = read_checkpoints_csv(column, SITE.crs, "egm96")     # the check-point reader is the same reader
    assert [truth[i].X[2] for i in "ABC"] == pytest.approx([points[i][2] for i in "ABC"])


def test_a_projected_file_in_a_geoid_datum_needs_its_crs(tmp_path):
    path = tmp_path / "gcps.csv"
    path.write_text("id,easting,northing,height\nA,330000.0,4430000.0,190.0\n")
    with pytest.raises(GeorigInputError) as info:
        read_gcps(path, None, height_datum="egm96")
    assert "gcps.csv" in str(info.value) and "--crs" in str(info.value)
    bad = tmp_path / "bad.csv"
    bad.write_text("id,easting,northing,height,vertical_datum\nA,330000.0,4430000.0,190.0,navd88\n")
    with pytest.raises(GeorigInputError) as info:
        read_gcps(bad, SITE.crs)
    assert "bad.csv:2:" in str(info.value) and "navd88" in str(info.value)


@pytest.mark.parametrize("geographic", [False, True])
def test_pnp_on_orthometric_gcps_lands_on_the_ellipsoidal_camera_centre(tmp_path, geographic):
    scene = make_scene(seed=5, n_points=14, noise_px=0.3, n_blunders=0)
    calib = tmp_path / "calib.json"
    calib.write_text(json.dumps({"format": "georig-calibration", "version": 1, **scene.camera.to_dict(),
                                 "rmse_px": 0.3}))
    header = "id,lat,lon,height" if geographic else "id,easting,northing,height"
    gcps = tmp_path / "gcps.csv"
    gcps.write_text("\n".join([header] + _orthometric_rows(scene.gcps, SITE.crs, geographic)) + "\n")
    marks = write_marks(tmp_path / "marks.csv", [Mark("img.jpg", i, u, v) for i, u, v in scene.marks])
    centres = {}
    for datum in ("egm96", None):
        out = tmp_path / f"poses_{datum}.json"
        argv = ["pnp", "--calib", str(calib), "--gcps", str(gcps), "--marks", str(marks), "--crs", SITE.crs,
                "-o", str(out)] + (["--gcp-datum", datum] if datum else [])
        assert main(argv) == 0
        centres[datum] = np.asarray(read_poses(out)["images"][0]["position"], float)
    assert np.linalg.norm(centres["egm96"] - scene.C_world) < 0.10                    # metres, all three axes
    assert centres[None][2] - scene.C_world[2] == pytest.approx(-N_COLUMBUS_M, abs=0.2)  # unconverted: 34 m too high


def test_the_cli_offers_the_core_datums():
    """The CLI spells them out (its --help must not import NumPy): they must stay the core's."""
    assert set(VERTICAL_DATUM_CHOICES) == set(VERTICAL_DATUMS)
