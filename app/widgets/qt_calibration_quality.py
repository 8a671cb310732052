"""How good and how complete a calibration is: the projection 1-sigma map and the "next views" hint.

Shows a `core.calibration.CalibrationResult`'s `uncertainty` (the stated 1-sigma per heat-map cell, px, and where
it comes from: the covariance and the fold check, views left out in turn) and its `coverage` (ROS camera_calibration's
X / Y / Size / Skew bars, the radius the corners reach, and where to hold the board next). Display only: every
number is computed in core/calibration.
"""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import QRectF
from PySide6.QtGui import QColor, QPainter
from PySide6.QtWidgets import QGridLayout, QLabel, QProgressBar, QVBoxLayout, QWidget

from core.calibration.relocation import why_as_detected


class QtUncertaintyMap(QWidget):
    """The stated projection 1-sigma per image cell (px), green (small) to red (>= `worst_px`); grey: no data."""

    def __init__(self, parent=None, worst_px: float = 0.5):
        super().__init__(parent)
        self.grid: np.ndarray | None = None
        self.worst_px = worst_px
        self.setMinimumSize(160, 120)
        self.setObjectName("uncertainty_map")

    def set_grid(self, grid: np.ndarray | None) -> None:
        self.grid = None if grid is None else np.asarray(grid, dtype=float)
        self.update()

    def paintEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor("#eeeeee"))
        if self.grid is None:
            return
        rows, cols = self.grid.shape
        side = min(self.width() / cols, self.height() / rows)   # square cells: the image's own proportions
        left, top = (self.width() - side * cols) / 2, (self.height() - side * rows) / 2
        painter.fillRect(QRectF(left, top, side * cols, side * rows), QColor("#c8c8c8"))
        for r in range(rows):
            for c in range(cols):
                value = self.grid[r, c]
                if not np.isfinite(value):
                    continue
                t = min(1.0, value / self.worst_px)
                painter.fillRect(QRectF(left + c * side, top + r * side, side, side),
                                 QColor(int(255 * t), int(200 * (1 - t)) + 40, 60))
        painter.end()

    def range_text(self) -> str:
        """The smallest and largest cell values, px ("" without data)."""
        if self.grid is None or not np.any(np.isfinite(self.grid)):
            return ""
        return f"{np.nanmin(self.grid):.3f}-{np.nanmax(self.grid):.3f} px across the image"


class QtCalibrationQuality(QWidget):
    """Uncertainty map, its summary line, the coverage bars and the next-views hints of one result."""

    BARS = (("x", "X"), ("y", "Y"), ("size", "Size"), ("skew", "Skew"))

    def __init__(self, parent=None):
        super().__init__(parent)
        self.map = QtUncertaintyMap()
        self.summary = QLabel("")
        self.summary.setWordWrap(True)
        self.summary.setObjectName("uncertainty_summary")
        self.bars: dict[str, QProgressBar] = {}
        bars = QGridLayout()
        for row, (key, title) in enumerate(self.BARS):
            bar = QProgressBar()
            bar.setRange(0, 100)
            bar.setFormat(f"{title} %p %")
            bars.addWidget(QLabel(title), row, 0)
            bars.addWidget(bar, row, 1)
            self.bars[key] = bar
        self.hints = QLabel("")
        self.hints.setWordWrap(True)
        self.hints.setObjectName("next_views")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        legend = QLabel(f"Projection 1-sigma where the views put data (green: 0 px, red: {self.map.worst_px:g} px or "
                        "more; grey: no corners)")
        legend.setWordWrap(True)
        layout.addWidget(self.hints)  # first: what to do next, where a short window still shows it
        layout.addWidget(legend)
        layout.addWidget(self.map, 1)
        layout.addWidget(self.summary)
        layout.addLayout(bars)

    def set_result(self, result) -> None:
        uncertainty = getattr(result, "uncertainty", None) or {}
        coverage = getattr(result, "coverage", None) or {}
        self.map.set_grid(uncertainty.get("map"))
        stated = uncertainty.get("stated_px")
        if stated is None:
            self.summary.setText("no projection uncertainty")
        else:
            splits = uncertainty.get("split_px") or []
            halves = (f"; views left out {np.mean(splits):.3f} &plusmn; {uncertainty['split_spread_px']:.3f} px "
                      f"({len(splits)} folds)") if splits else "; no fold check (fewer than 6 views)"
            near = uncertainty.get("at_board_distance")
            near = f"; at the boards' distance ({near['distance_m']:.2f} m) {near['rms_px']:.3f} px" if near else ""
            spread = self.map.range_text()
            relocated = _relocation_text(getattr(result, "relocation", None) or {})
            self.summary.setText(f"stated <b>{stated:.3f} px</b>{', ' + spread if spread else ''} (covariance "
                                 f"{uncertainty['covariance_px']:.3f} px{halves}{near}); corners reach "
                                 f"{100 * coverage.get('radius_reach', 0):.0f} % of the way to the image corners"
                                 f"{relocated}")
        for key, bar in self.bars.items():
            bar.setValue(int(round(100 * coverage.get("bars", {}).get(key, 0.0))))
        hints = coverage.get("next_views") or []
        if not coverage:   # no board views (none yet, or a calibration from a file): nothing is complete
            self.hints.setText("<b>Next views:</b> no board views yet")
        else:
            self.hints.setText("<b>Next views:</b> " + ("; ".join(hints) if hints else "the set is complete"))


def _relocation_text(relocation: dict) -> str:
    """The summary's clause on the corners located again in the lens's tangent planes (core/calibration/
    relocation.py), or on why a video's were not."""
    if relocation.get("views"):
        bias = relocation.get("detector_outward_px")
        return (f"; corners of {relocation['views']} views located again in the lens's tangent planes"
                + (f" (the detector's {bias:+.3f} px outward bias removed)" if bias is not None else ""))
    check = relocation.get("video_check")
    if check and not check["relocated"]:
        return f"; corners as detected ({why_as_detected(check, short=True)})"
    return ""
