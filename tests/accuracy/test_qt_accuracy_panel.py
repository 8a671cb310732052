"""The accuracy panel shows measured points with their ellipses and residuals, and opens the report."""
from __future__ import annotations

import numpy as np

from core.measure import write_points_csv


def test_panel_shows_points_ellipses_and_opens_report(qtbot, close_range, tmp_path, monkeypatch):
    from PySide6.QtCore import Qt
    from PySide6.QtGui import QDesktopServices

    from app.panels.qt_accuracy_panel import QtAccuracyPanel

    drive, points = close_range
    points_csv = write_points_csv(tmp_path / "points.csv", points)
    panel = QtAccuracyPanel()
    qtbot.addWidget(panel)
    assert not panel.open_report_button.isEnabled()
    panel.load(points_csv=points_csv, truth_csv=drive.truth_csv, report_dir=tmp_path / "report")
    assert panel.points_table.rowCount() == 12 and panel.residuals_table.rowCount() == 12
    assert panel.ellipse_count == 12
    assert "horizontal accuracy at 95 %" in panel.summary.text()
    # the table shows the residual in cm of the first point
    first = panel.assessment.residuals[0]
    assert panel.residuals_table.item(0, 2).text() == f"{100 * first.d[0]:.1f}"
    assert (tmp_path / "report" / "report.html").is_file()
    opened = []
    monkeypatch.setattr(QDesktopServices, "openUrl", lambda url: opened.append(url.toLocalFile()) or True)
    qtbot.mouseClick(panel.open_report_button, Qt.MouseButton.LeftButton)
    assert opened == [str(tmp_path / "report" / "report.html")]


def test_ellipse_outline_is_the_95_percent_contour():
    from app.panels.qt_accuracy_panel import ellipse_outline

    cov = np.array([[0.04 ** 2, 0.0], [0.0, 0.01 ** 2]])
    outline = ellipse_outline(cov, 2.0)
    d2 = np.einsum("ni,ij,nj->n", outline, np.linalg.inv(cov), outline)
    assert np.allclose(d2, 4.0)
    assert abs(np.abs(outline[:, 0]).max() - 0.08) < 1e-12  # semi-major 2 x 4 cm along E
