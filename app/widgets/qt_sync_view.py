"""Clock sync view: a clip's car speed (Tesla SEI) against the GNSS trajectory's speed over UTC, the car's curve
shifted by the fitted offset (`core.sync.offset`), with the offset, its 1-sigma, the method and the verdict.

Draws what `app.models.trajectory_data.CarTelemetry` holds; computes nothing (the panel runs the sync as a job). A clip
without SEI (or without a sync) shows its one-line message instead of the plot.
"""
from __future__ import annotations

import html

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QVBoxLayout, QWidget

from app.widgets.qt_plot import QtPlotWidget
from core.numbers import signed

QWIDGETSIZE_MAX = (1 << 24) - 1

SEI_COLOUR = (200, 0, 140)          # the car's own telemetry, here and on the plan view
SEI_RAW_COLOUR = (200, 0, 140, 110)
GNSS_COLOUR = (30, 30, 30)
VERDICT_COLOURS = {"constrained": "#0a8a0a", "weak": "#b36b00", "unconstrained": "#c00"}


def sync_text(item) -> str:
    """The result line for a clip (rich text): offset, 1-sigma, method, verdict, speed scale."""
    name = html.escape(item.video.name)
    sync = item.sync
    if sync is None:
        return f"<span style='color:#b00'>{html.escape(item.message)}</span>"
    colour = VERDICT_COLOURS.get(sync.verdict, "#000")
    text = (f"<b>{name}</b>: offset <b>{signed(sync.time_offset_s, 3)} s</b> ± {sync.sigma_s * 1000:.1f} ms (1-sigma), "
            f"method {html.escape(sync.method)}, verdict <b style='color:{colour}'>{html.escape(sync.verdict)}</b>")
    details = [f"add to the {html.escape(item.time_source)} frame times", f"{sync.frames} frames with SEI"]
    if np.isfinite(sync.speed_scale):
        details.append(f"car speed = {sync.speed_scale:.3f} x GNSS")
    text += "; " + ", ".join(details)
    if sync.verdict == "unconstrained":
        text += " (the drive has no speed change or turn to time it by)"
    if sync.warnings:
        text += f"<br><span style='color:#b36b00'>{html.escape(sync.warnings[0])}</span>"
    return text


class QtSyncView(QWidget):
    """Speed of the GNSS trajectory and of the car (SEI) against UTC for one clip; a clip chooser for several."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.items: list = []          # the CarTelemetry shown (one at a time, chosen in `clip`)
        self.clip = QComboBox()
        self.clip.setObjectName("sync_clip")
        self.clip.currentIndexChanged.connect(self._show)
        self.result = QLabel("")
        self.result.setObjectName("sync_result")
        self.result.setWordWrap(True)
        self.result.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.plot = QtPlotWidget(title="Clock sync: speed, GNSS trajectory and car (SEI)",
                                  axisItems={"bottom": pg.DateAxisItem(orientation="bottom", utcOffset=0)})
        self.plot.setLabel("left", "speed", units="m/s")
        self.plot.setLabel("bottom", "UTC")
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.legend = self.plot.addLegend(offset=(10, 10))
        self.gnss_curve = pg.PlotDataItem(pen=pg.mkPen(GNSS_COLOUR, width=2), name="GNSS trajectory")
        self.raw_curve = pg.PlotDataItem(pen=pg.mkPen(SEI_RAW_COLOUR, width=1.5, style=Qt.PenStyle.DashLine),
                                         name="car (SEI), clip clock")
        self.sei_curve = pg.PlotDataItem(pen=pg.mkPen(SEI_COLOUR, width=1.5), name="car (SEI), shifted")
        for curve in (self.gnss_curve, self.raw_curve, self.sei_curve):
            self.plot.addItem(curve)
        top = QHBoxLayout()
        top.addWidget(QLabel("clip"))
        top.addWidget(self.clip, 1)
        self.clip_row = QWidget()
        self.clip_row.setLayout(top)
        top.setContentsMargins(0, 0, 0, 0)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.clip_row)
        layout.addWidget(self.result)
        layout.addWidget(self.plot, 1)
        self.show_message("")

    # --- what the panel calls -----------------------------------------------------------------------------
    def show_message(self, text: str, details: str = "") -> None:
        """No clip to show: one line (the whole reason in its tooltip), no plot; the view shrinks to the line."""
        self.items = []
        self.clip.blockSignals(True)
        self.clip.clear()
        self.clip.blockSignals(False)
        self.clip_row.setVisible(False)
        self._draw(None)
        self.result.setText(f"<span style='color:#b00'>{html.escape(text)}</span>" if text else "")
        self.result.setToolTip(details)
        self.setMaximumHeight(max(self.result.sizeHint().height(), 20) + 8)

    def show_telemetry(self, items: list) -> None:
        """`app.models.trajectory_data.CarTelemetry` per clip; the first one with a sync is shown."""
        if not items:
            self.show_message("No video in the project: nothing to sync (Car telemetry... opens a Tesla clip).")
            return
        if not any(item.sync is not None for item in items):
            self.show_message("; ".join(item.message for item in items),
                              "\n".join(item.details for item in items if item.details))
            return
        self.setMaximumHeight(QWIDGETSIZE_MAX)
        self.result.setToolTip("")
        self.items = list(items)
        self.clip.blockSignals(True)
        self.clip.clear()
        for item in self.items:
            state = item.sync.verdict if item.sync is not None else "no sync"
            self.clip.addItem(f"{item.video.name} ({state})")
        self.clip.blockSignals(False)
        self.clip_row.setVisible(len(self.items) > 1)
        first = next(i for i, item in enumerate(self.items) if item.sync is not None)
        self.clip.setCurrentIndex(first)
        self._show(first)

    # --- drawing ------------------------------------------------------------------------------------------
    def _show(self, index: int) -> None:
        if not 0 <= index < len(self.items):
            return
        item = self.items[index]
        self.result.setText(sync_text(item))
        self.result.setToolTip(item.details)
        self._draw(item)

    def _draw(self, item) -> None:
        sync = item.sync if item is not None else None
        self.plot.setVisible(sync is not None)
        if sync is None:
            for curve in (self.gnss_curve, self.raw_curve, self.sei_curve):
                curve.setData([], [])
            return
        t = sync.profiles["t_utc"]
        speed = sync.profiles["sei_speed_mps"]
        self.gnss_curve.setData(item.gnss_t_utc, item.gnss_speed_mps)
        self.raw_curve.setData(t - sync.time_offset_s, speed)
        self.sei_curve.setData(t, speed)
        self.legend.getLabel(self.sei_curve).setText(f"car (SEI), shifted {signed(sync.time_offset_s, 3)} s")
        self.legend.getLabel(self.raw_curve).setText(f"car (SEI), {item.time_source} clock")
        values = np.concatenate([item.gnss_speed_mps, speed])
        values = values[np.isfinite(values)]
        if values.size:
            low, high = float(values.min()), float(values.max())
            # headroom above the curves for the legend
            self.plot.setYRange(max(0.0, low - 0.5), high + 0.9 * (high - low) + 1.0, padding=0)
        self.plot.setXRange(float(t.min()) - 1.0, float(t.max()) + 1.0, padding=0)

    def curves(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """What is drawn (x, y per curve): `gnss`, `sei` (shifted by the offset), `sei_clip_clock`."""
        return {name: tuple(np.asarray(a) for a in curve.getData())
                for name, curve in (("gnss", self.gnss_curve), ("sei", self.sei_curve),
                                    ("sei_clip_clock", self.raw_curve))}
