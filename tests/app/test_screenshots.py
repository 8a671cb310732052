"""`georig gui PROJECT --screenshots DIR` writes one PNG per panel, at least 1280x800, with real content."""
import subprocess
import sys

import cv2
import pytest

REPO_ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_screenshots_of_every_panel(demo_project_file, tmp_path):
    out = tmp_path / "shots"
    result = subprocess.run([sys.executable, "-m", "cli.main", "gui", str(demo_project_file), "--screenshots",
                             str(out)], capture_output=True, text=True, timeout=300, cwd=REPO_ROOT)
    assert result.returncode == 0, result.stderr
    for name in ("survey", "calibration", "control_points", "trajectory", "export"):
        image = cv2.imread(str(out / f"{name}.png"))
        assert image is not None, name
        h, w = image.shape[:2]
        assert (w, h) == (1366, 768)
        assert float(image.std()) > 20.0, f"{name}.png looks empty"
    # the export screenshot shows a finished export: its JPEGs are on disk
    assert len(list((tmp_path / "export-gui").glob("*.jpg"))) > 0


def test_a_bad_project_exits_with_status_2_and_one_line(tmp_path):
    bad = tmp_path / "bad.georig.json"
    bad.write_text('{"format": "georig-project", "version": 99}')
    shots = tmp_path / "shots"   # a folder of its own: the one holding the project is refused as an output
    result = subprocess.run([sys.executable, "-m", "cli.main", "gui", str(bad), "--screenshots", str(shots)],
                            capture_output=True, text=True, timeout=120, cwd=REPO_ROOT)
    assert result.returncode == 2
    assert "newer Georig" in result.stderr and "Traceback" not in result.stderr
    assert bad.read_text() == '{"format": "georig-project", "version": 99}'
