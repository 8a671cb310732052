"""The calibration quality widget shows the stated projection 1-sigma, its sources, the bars and the hints."""
from __future__ import annotations

import numpy as np

from app.widgets.qt_calibration_quality import QtCalibrationQuality


def _synthetic_result():
    from core.calibration.board import board_object_points
    from core.calibration.detect import Detection
    from core.calibration.pipeline import solve_views
    from core.camera.model import CameraModel
    from core.synthetic.checkerboard import CheckerboardRenderer, diverse_poses

    truth = CameraModel("pinhole", (800, 600), np.array([[640.0, 0, 402.3], [0, 641.5, 297.8], [0, 0, 1]]),
                        [-0.28, 0.08, 0.0, 0.0, 0.0])
    renderer = CheckerboardRenderer.__new__(CheckerboardRenderer)  # poses and truth only: no ray map needed
    renderer.camera, renderer.board_size, renderer.square_m = truth, (9, 6), 0.03
    renderer.object_points = board_object_points((9, 6), 0.03)
    rng = np.random.default_rng(2)
    poses = diverse_poses(renderer, 16, np.random.default_rng(1), size_range=(0.3, 0.55))
    detections = [Detection(label=f"v{k}", source="synthetic", frame_index=None, t_video_s=None,
                            image_size=truth.image_size, reason="", edge_width_px=2.0,
                            corners=renderer.corners_px(R, t) + rng.normal(0, 0.1, (54, 2)))
                  for k, (R, t) in enumerate(poses)]
    return solve_views(detections, (9, 6), 0.03, "pinhole")


def test_quality_widget_shows_the_numbers(qtbot):
    result = _synthetic_result()
    widget = QtCalibrationQuality()
    qtbot.addWidget(widget)
    widget.set_result(result)
    text = widget.summary.text()
    assert f"{result.uncertainty['stated_px']:.3f} px" in text
    assert f"{result.uncertainty['covariance_px']:.3f} px" in text and "5 folds" in text
    assert f"{result.uncertainty['at_board_distance']['rms_px']:.3f} px" in text
    for key, bar in widget.bars.items():
        assert bar.value() == int(round(100 * result.coverage["bars"][key]))
    assert widget.hints.text().startswith("<b>Next views:</b>")
    for hint in result.coverage["next_views"]:
        assert hint in widget.hints.text()
    assert widget.map.grid.shape == result.heat.shape
    assert "tangent planes" not in text  # corners given as numbers: nothing was located again
    result.relocation = {"views": 16, "median_move_px": 0.021, "detector_outward_px": 0.006}
    widget.set_result(result)
    assert "corners of 16 views located again" in widget.summary.text() and "+0.006 px" in widget.summary.text()
    result.relocation = {"views": 0, "video_check": {"video_bias_px": 0.004, "limit_px": 0.015, "relocated": False}}
    widget.set_result(result)
    assert "corners as detected" in widget.summary.text() and "+0.004 px" in widget.summary.text()
    assert "located again" not in widget.summary.text()
    widget.set_result(None)
    assert widget.summary.text() == "no projection uncertainty" and widget.map.grid is None


def test_the_calibration_panel_shows_the_quality_of_the_reopened_calibration(window):
    panel = window.panel("calibration")
    assert f"{panel.result.uncertainty_px:.3f} px" in panel.quality.summary.text()
    assert panel.quality.map.grid is not None

def test_no_board_views_is_not_a_complete_set(qtbot):
    """Before any calibration (and for a calibration from a file) the hints said "the set is complete"."""
    widget = QtCalibrationQuality()
    qtbot.addWidget(widget)
    widget.set_result(None)
    assert "complete" not in widget.hints.text() and "no board views yet" in widget.hints.text()


def test_the_map_keeps_the_images_proportions_and_states_its_range(qtbot):
    """The map filled its pane, so an 800x600 image's cells were drawn 4x wider than tall in a wide pane
    (looked at in a real X session), and all green at 0.07 px it said nothing of where the calibration is weaker."""
    result = _synthetic_result()
    widget = QtCalibrationQuality()
    qtbot.addWidget(widget)
    widget.set_result(result)
    widget.map.resize(640, 120)
    image = widget.map.grab().toImage()
    background = image.pixelColor(0, 0)
    drawn = [x for x in range(image.width()) if image.pixelColor(x, image.height() // 2) != background]
    rows, cols = result.heat.shape
    width = drawn[-1] - drawn[0] + 1
    assert abs(width - 120 * cols / rows) <= 2                 # square cells, as tall as the pane allows
    grid = result.uncertainty_map
    assert f"{np.nanmin(grid):.3f}-{np.nanmax(grid):.3f} px across the image" in widget.summary.text()
