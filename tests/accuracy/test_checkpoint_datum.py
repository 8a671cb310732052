"""Check points stated above the geoid are converted to ellipsoidal heights before they meet Georig's measured
points (which are ellipsoidal), by the CLI option or a per-point `vertical_datum` column; mixed, they would put
the vertical error at the geoid undulation (34.4 m at the test site)."""
from __future__ import annotations

import csv
import json

import pytest

from cli.main import main
from core.accuracy import read_checkpoints_csv
from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.geo.geoid import EGM96, to_datum

CRS = "EPSG:32617"


def _egm96_copy(truth_csv, path, with_column: bool):
    """The check points with their heights above EGM96 (H = h - N, N from the bundled grid)."""
    with open(truth_csv, newline="") as handle:
        rows = list(csv.DictReader(handle))
    crs = ProjectedCRS(CRS)
    for row in rows:
        lat, lon = crs.to_geographic(float(row["easting"]), float(row["northing"]))
        row["height"] = f"{float(to_datum(EGM96, lat, lon, float(row['height']))):.4f}"
        if with_column:
            row["vertical_datum"] = "egm96"
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def test_geoid_heights_are_converted_not_mixed(close_range, tmp_path, capsys):
    drive, _ = close_range
    truth = read_checkpoints_csv(drive.truth_csv, CRS)
    by_option = read_checkpoints_csv(_egm96_copy(drive.truth_csv, tmp_path / "h.csv", False), CRS, "egm96")
    by_column = read_checkpoints_csv(_egm96_copy(drive.truth_csv, tmp_path / "c.csv", True), CRS)
    for point_id, point in truth.items():
        assert abs(by_option[point_id].X[2] - point.X[2]) < 1e-3
        assert abs(by_column[point_id].X[2] - point.X[2]) < 1e-3
    # Through the CLI: the same vertical RMSE as with ellipsoidal check points, 34 m without the option.
    points_csv = tmp_path / "points.csv"
    assert main(["measure", "--frames", str(drive.frames_csv), "--calib", str(drive.calib_json), "--marks",
                 str(drive.marks_csv), "-o", str(points_csv)]) == 0
    rmse_u = {}
    for name, extra in (("ellipsoid", []), ("converted", ["--truth-datum", "egm96"]), ("mixed", [])):
        truth_file = drive.truth_csv if name == "ellipsoid" else tmp_path / "h.csv"
        assert main(["accuracy", "--measured", str(points_csv), "--truth", str(truth_file), *extra,
                     "-o", str(tmp_path / name)]) == 0
        rmse_u[name] = json.loads((tmp_path / name / "accuracy.json").read_text())["stats"]["U"]["rmse"]
    capsys.readouterr()
    assert abs(rmse_u["converted"] - rmse_u["ellipsoid"]) < 1e-3
    assert abs(rmse_u["mixed"] - 34.4) < 0.1


def test_unknown_datum_in_the_column_names_the_line(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("id,easting,northing,height,vertical_datum\nA,328000,4430000,200,navd88\n")
    with pytest.raises(GeorigInputError, match=r"t\.csv:2: unknown vertical datum"):
        read_checkpoints_csv(path, CRS)
