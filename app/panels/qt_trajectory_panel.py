"""Trajectory panel: plan view coloured by fix quality with the frame positions (the paper's Fig. 4), heading
and speed against time, the video spans over the GNSS span, gaps highlighted; hover shows time, quality, sigmas.
Clips that carry Tesla SEI telemetry (the project's videos, or one opened with "Car telemetry...") add the car's
own track to the plan view and a clock-sync plot (`app.widgets.qt_sync_view`): both come from a job after the trajectory.
A trajectory or project clip with camera telemetry (GoPro GPMF, CAMM) adds its clock and orientation report and the
camera's heading beside the track's on the heading plot, from another job.
"""
from __future__ import annotations

import datetime as dt
import html
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QFileDialog, QHBoxLayout, QLabel, QPushButton, QSplitter, QVBoxLayout)

from app.widgets.qt_plot import QtPlotWidget
from app.panels.qt_panel import QtPanel
from app.widgets.qt_sync_view import SEI_COLOUR, QtSyncView
from app.models.trajectory_data import (
    QUALITY_COLOURS, CameraOrientation, CarTelemetry, TrajectoryPlotData, camera_orientation, load_car_telemetry,
    load_plot_data)
from core.project import SetSetting
from core.trajectory.model import Quality

VIDEO_BRUSH = (45, 108, 223, 50)
GAP_BRUSH = (220, 0, 0, 70)
CAMERA_HEADING_COLOUR = (230, 120, 0)


def _utc_text(t: float) -> str:
    return dt.datetime.fromtimestamp(t, dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"


def no_heading_text(data: TrajectoryPlotData) -> str:
    """What the heading plot says when the trajectory gives no heading at all (a static or nearly static file)."""
    top = float(np.nanmax(data.speed_mps)) if np.any(np.isfinite(data.speed_mps)) else 0.0
    return (f"Heading: none, the antenna never moves faster than {data.min_speed_mps:g} m/s (top speed "
            f"{top:.2f} m/s): a static or nearly static file has no direction of travel")


def _quality_name(q: int) -> str:
    try:
        return Quality(int(q)).name.lower()
    except ValueError:
        return f"Q{q}"


class QtTrajectoryPanel(QtPanel):
    name = "trajectory"
    title = "Trajectory"

    def __init__(self, context, parent=None):
        super().__init__(context, parent)
        self.data: TrajectoryPlotData | None = None
        self.telemetry: list[CarTelemetry] = []      # drawn: the SEI tracks and the sync view
        self.extra_clips: list[Path] = []            # clips opened with "Car telemetry..." (not in the project)
        self._sei_items: list = []
        self.camera: list[CameraOrientation] = []    # camera-telemetry reports of the trajectory and clips
        self._camera_items: list = []
        self.header = QLabel("No trajectory yet: open a GNSS file (RTKLIB .pos, NMEA, GPX, CSV).")
        self.header.setWordWrap(True)
        self.header.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.camera_text = QLabel("")
        self.camera_text.setObjectName("trajectory_camera")
        self.camera_text.setStyleSheet("font-family: monospace;")
        self.camera_text.setWordWrap(True)
        self.camera_text.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.camera_text.hide()
        self.hover = QLabel("")
        self.hover.setObjectName("trajectory_hover")
        self.hover.setStyleSheet("font-family: monospace;")
        open_button = QPushButton("Open trajectory...")
        open_button.clicked.connect(self._choose_file)
        reload_button = QPushButton("Reload")
        reload_button.clicked.connect(self.reload)
        telemetry_button = QPushButton("Car telemetry...")
        telemetry_button.setToolTip("Open a Tesla clip: its own SEI track over the GNSS one and its clock offset")
        telemetry_button.clicked.connect(self._choose_clip)
        self.sync_view = QtSyncView()
        self.sync_view.setObjectName("trajectory_sync")

        self.plan = QtPlotWidget(title="Plan view (antenna), coloured by fix quality")
        self.plan.setAspectLocked(True)
        self.plan.showGrid(x=True, y=True, alpha=0.3)
        self.plan.setLabel("bottom", "easting", units="m")
        self.plan.setLabel("left", "northing", units="m")
        self.plan_legend = self.plan.addLegend(offset=(10, 10))

        self.heading = QtPlotWidget(title="Heading (true north)",
                                     axisItems={"bottom": pg.DateAxisItem(orientation="bottom", utcOffset=0)})
        self.heading.setLabel("left", "heading", units="deg")
        self.speed = QtPlotWidget(title="Speed", axisItems={"bottom": pg.DateAxisItem(orientation="bottom",
                                                                                        utcOffset=0)})
        self.speed.setLabel("left", "speed", units="m/s")
        self.timeline = QtPlotWidget(title="Coverage: GNSS span (grey), videos (blue), gaps (red)",
                                      axisItems={"bottom": pg.DateAxisItem(orientation="bottom", utcOffset=0)})
        self.timeline.setMaximumHeight(150)
        self.timeline.getAxis("left").setTicks([[(0, "GNSS"), (1, "video")]])
        for plot in (self.speed, self.timeline):
            plot.setXLink(self.heading)
        for plot in (self.heading, self.speed, self.timeline):
            plot.showGrid(x=True, y=True, alpha=0.3)
        self.cursor_lines = [pg.InfiniteLine(angle=90, pen=pg.mkPen((80, 80, 80), style=Qt.PenStyle.DashLine))
                             for _ in range(3)]
        for plot, line in zip((self.heading, self.speed, self.timeline), self.cursor_lines):
            plot.addItem(line, ignoreBounds=True)
        self.plan_marker = pg.ScatterPlotItem(size=16, pen=pg.mkPen("k", width=2), brush=None, symbol="o")
        self._proxies = [pg.SignalProxy(p.scene().sigMouseMoved, rateLimit=30, slot=self._make_hover(p))
                         for p in (self.plan, self.heading, self.speed)]

        right = QSplitter(Qt.Orientation.Vertical)
        for widget in (self.heading, self.speed, self.sync_view, self.timeline):
            right.addWidget(widget)
        right.setSizes([200, 200, 330, 120])
        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(self.plan)
        splitter.addWidget(right)
        splitter.setSizes([700, 600])
        buttons = QHBoxLayout()
        buttons.addWidget(open_button)
        buttons.addWidget(reload_button)
        buttons.addWidget(telemetry_button)
        buttons.addStretch(1)
        buttons.addWidget(self.hover)
        layout = QVBoxLayout(self)
        layout.addWidget(self.header)
        layout.addWidget(self.camera_text)
        layout.addLayout(buttons)
        layout.addWidget(splitter, 1)

    # --- loading ------------------------------------------------------------------------------------------
    def on_project_replaced(self) -> None:
        self.reload()

    def on_project_changed(self, topic: str) -> None:
        if topic in ("trajectory.path", "trajectory.gnss_time", "export.videos", "export.time_source",
                     "export.time_offset_s", "export.fps", "export.crs", "export.time_zone"):
            self.reload()

    def _choose_file(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Open a GNSS trajectory", "",
                                              "Trajectories (*.pos *.nmea *.log *.txt *.gpx *.csv);;All files (*)")
        if path:
            self.context.push(SetSetting("trajectory", "path", Path(path)))

    def reload(self) -> None:
        project = self.project
        if project.trajectory.path is None:
            self._clear("No trajectory yet: open a GNSS file (RTKLIB .pos, NMEA, GPX, CSV).")
            return
        ex = project.export
        frames_csv = ex.output_dir / "frames.csv" if ex.output_dir else None
        self.context.jobs.start("Reading the trajectory", load_plot_data, project.trajectory.path,
                                project.trajectory.gnss_time, list(ex.videos), ex.time_source, ex.time_offset_s,
                                ex.fps, ex.crs, ex.start, ex.end, frames_csv, on_done=self.show_data,
                                on_failed=lambda exc: self._clear(f"Trajectory not shown: {exc}"))

    def _clear(self, message: str) -> None:
        self.data = None
        self.telemetry = []
        self._sei_items = []
        self.show_camera([])
        for plot in (self.plan, self.heading, self.speed, self.timeline):
            plot.clear()
        self.plan_legend.clear()
        self.plan.setLabel("bottom", "easting", units="m")
        self.plan.setLabel("left", "northing", units="m")
        self.heading.setTitle("Heading (true north)")
        self.sync_view.show_message("")
        self.header.setText(message)

    def _choose_clip(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Open a Tesla clip (car telemetry in SEI)", "",
                                              "Videos (*.mp4 *.mov);;All files (*)")
        if path:
            self.open_clip(Path(path))

    def open_clip(self, path: Path) -> None:
        """Show a clip's car telemetry and sync beside the project's videos (the project is not changed)."""
        if path not in self.extra_clips:
            self.extra_clips.append(path)
        self.load_telemetry()

    def _telemetry_clips(self) -> list[Path]:
        clips = list(self.project.export.videos)
        return clips + [c for c in self.extra_clips if c not in clips]

    def load_telemetry(self) -> None:
        """The SEI track and clock sync of every clip, as a job over the trajectory shown."""
        if self.data is None:
            if self.extra_clips:
                self.sync_view.show_message("Open a GNSS trajectory first: the car's clock is synced against it.")
            return
        clips = self._telemetry_clips()
        if not clips:
            self.show_telemetry([])
            return
        ex = self.project.export
        self.sync_view.show_message("")
        self.sync_view.result.setText("Reading the car telemetry (SEI) and syncing its clock...")
        self.context.jobs.start("Syncing the car telemetry", load_car_telemetry, clips, self.data, ex.time_source,
                                ex.time_zone, ex.start, ex.end, key="car telemetry", on_done=self.show_telemetry,
                                on_failed=lambda exc: self.sync_view.show_message(f"Car telemetry not shown: {exc}"))

    def show_telemetry(self, items: list[CarTelemetry]) -> None:
        """Draw each clip's SEI track on the plan view (own colour, legend entry) and its sync."""
        for item in self._sei_items:
            self.plan.removeItem(item)
            self.plan_legend.removeItem(item)
        self._sei_items = []
        self.telemetry = list(items)
        if self.data is None:
            return
        e0, n0 = self.origin
        for item in self.telemetry:
            if item.easting.size:
                curve = pg.PlotDataItem(item.easting - e0, item.northing - n0, pen=pg.mkPen(SEI_COLOUR, width=2),
                                        name=f"car SEI track, {item.video.name}")
                curve.setZValue(10)   # over the planned frames
                self.plan.addItem(curve)
                self._sei_items.append(curve)
        self.sync_view.show_telemetry(self.telemetry)

    # --- drawing ------------------------------------------------------------------------------------------
    def show_data(self, data: TrajectoryPlotData) -> None:
        self.data = data
        trajectory = data.trajectory
        t = trajectory.t_utc
        for plot in (self.plan, self.heading, self.speed, self.timeline):
            plot.clear()
        self.plan_legend.clear()
        self._sei_items = []
        e0, n0 = float(np.mean(data.easting)), float(np.mean(data.northing))
        self.origin = (e0, n0)
        self.plan.setLabel("bottom", f"easting - {e0:.0f}", units="m")
        self.plan.setLabel("left", f"northing - {n0:.0f}", units="m")
        self.plan.plot(data.easting - e0, data.northing - n0, pen=pg.mkPen((150, 150, 150), width=1))
        for quality in sorted(set(int(q) for q in trajectory.quality)):
            mask = trajectory.quality == quality
            colour = QUALITY_COLOURS.get(quality, (0, 0, 0))
            self.plan.addItem(pg.ScatterPlotItem(
                data.easting[mask] - e0, data.northing[mask] - n0, size=6, pen=None, brush=pg.mkBrush(*colour),
                name=f"{_quality_name(quality)} ({int(mask.sum())})"))
        if data.frame_easting.size:
            self.plan.addItem(pg.ScatterPlotItem(
                data.frame_easting - e0, data.frame_northing - n0, size=9, symbol="t1",
                pen=pg.mkPen((20, 20, 120)), brush=pg.mkBrush(45, 108, 223, 160),
                name=f"{data.frames_label} ({data.frame_easting.size})"))
        self.plan.addItem(self.plan_marker)

        self.heading.plot(t, data.heading_true_deg, pen=None, symbol="o", symbolSize=3,
                          symbolBrush=(30, 30, 30), symbolPen=None)
        heading = data.heading_true_deg[np.isfinite(data.heading_true_deg)]
        if heading.size:
            self.heading.setTitle("Heading (true north)")
            self.heading.setYRange(max(0.0, heading.min() - 15.0), min(360.0, heading.max() + 15.0))
        else:
            self.heading.setTitle(no_heading_text(data))
        self.speed.plot(t, data.speed_mps, pen=pg.mkPen((30, 30, 30), width=1.5))
        self.speed.setYRange(0.0, max(1.0, 1.15 * float(np.nanmax(data.speed_mps))))
        self.timeline.addItem(pg.BarGraphItem(x0=[t[0]], x1=[t[-1]], y=[0], height=0.6,
                                              brush=(160, 160, 160), pen=None))
        for span in data.videos:
            self.timeline.addItem(pg.BarGraphItem(x0=[span.start_utc], x1=[span.end_utc], y=[1], height=0.6,
                                                  brush=(45, 108, 223), pen=None))
            for plot in (self.heading, self.speed):
                plot.addItem(pg.LinearRegionItem((span.start_utc, span.end_utc), movable=False,
                                                 brush=VIDEO_BRUSH, pen=pg.mkPen(None)))
        for start, end in data.gaps:
            for plot in (self.heading, self.speed, self.timeline):
                plot.addItem(pg.LinearRegionItem((start, end), movable=False, brush=GAP_BRUSH,
                                                 pen=pg.mkPen(None)))
        for plot, line in zip((self.heading, self.speed, self.timeline), self.cursor_lines):
            plot.addItem(line, ignoreBounds=True)
        self.timeline.setYRange(-0.6, 1.6)
        self.header.setText(self._summary_text(data))
        self._camera_items = []
        self.load_telemetry()
        self.load_camera()

    def load_camera(self) -> None:
        """The clock and orientation report of the trajectory file and the project's clips that carry camera
        telemetry (GoPro GPMF, CAMM), as a job over the trajectory shown."""
        clips = [self.project.trajectory.path, *self.project.export.videos]
        self.context.jobs.start("Reading the camera telemetry", camera_orientation, clips, self.data.trajectory,
                                key="camera telemetry", on_done=self.show_camera,
                                on_failed=lambda exc: self.show_camera([], f"Camera telemetry not shown: {exc}"))

    def show_camera(self, items: list[CameraOrientation], message: str = "") -> None:
        """Each clip's report under the header and its camera heading (aligned) over the track's heading."""
        for item in self._camera_items:
            self.heading.removeItem(item)
        self._camera_items = []
        self.camera = list(items)
        text = "\n\n".join(f"{item.video.name} (camera telemetry)\n{item.text}" for item in self.camera) or message
        self.camera_text.setText(text)
        self.camera_text.setVisible(bool(text))
        if self.data is None:
            return
        for item in self.camera:
            if item.t_utc.size:
                curve = pg.PlotDataItem(item.t_utc, item.camera_heading_deg % 360.0, pen=None, symbol="o",
                                        symbolSize=4, symbolBrush=CAMERA_HEADING_COLOUR, symbolPen=None)
                self.heading.addItem(curve)
                self._camera_items.append(curve)
        if self._camera_items:
            self.heading.setTitle("Heading: track (black), camera telemetry (orange)")

    def _summary_text(self, data: TrajectoryPlotData) -> str:
        trajectory = data.trajectory
        t = trajectory.t_utc
        rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else float("nan")
        counts = ", ".join(f"{_quality_name(q)} {int(np.sum(trajectory.quality == q))}"
                           for q in sorted(set(int(v) for v in trajectory.quality)))
        source = trajectory.source.name if trajectory.source else ""
        videos = "; ".join(f"{html.escape(v.video.name)}: {_utc_text(v.start_utc)[11:23]} - {_utc_text(v.end_utc)[11:23]}, "
                           f"{v.frame_times_utc.size} frames" for v in data.videos)
        covered = [v for v in data.videos if v.start_utc >= t[0] and v.end_utc <= t[-1]]
        text = (f"<b>{source}</b> ({trajectory.format}, times in {trajectory.time_scale}): {len(t)} epochs at "
                f"{rate:.1f} Hz, {_utc_text(t[0])} to {_utc_text(t[-1])[11:]}; quality: {counts}; "
                f"{len(data.gaps)} gap(s) over {data.gap_threshold_s:g} s; speed up to {np.nanmax(data.speed_mps):.1f} m/s; "
                f"CRS {data.crs_name}.")
        if data.videos:
            text += f"<br>Videos ({len(covered)} of {len(data.videos)} inside the GNSS span): {videos}"
        warnings = trajectory.warnings + [w for v in data.videos for w in v.warnings]
        if warnings:
            text += "<br><span style='color:#b00'>" + html.escape("; ".join(warnings[:3])) + "</span>"
        return text

    # --- hover --------------------------------------------------------------------------------------------
    def _make_hover(self, plot):
        def on_move(event):
            if self.data is None:
                return
            position = event[0]
            if not plot.sceneBoundingRect().contains(position):
                return
            point = plot.plotItem.vb.mapSceneToView(position)
            if plot is self.plan:
                e0, n0 = self.origin
                distance = np.hypot(self.data.easting - e0 - point.x(), self.data.northing - n0 - point.y())
                index = int(np.argmin(distance))
            else:
                index = int(np.clip(np.searchsorted(self.data.trajectory.t_utc, point.x()), 0,
                                    len(self.data.trajectory) - 1))
            self.show_epoch(index)
        return on_move

    def show_epoch(self, index: int) -> None:
        """Show epoch `index` in the hover read-out and mark it in every plot."""
        data = self.data
        trajectory = data.trajectory
        t = float(trajectory.t_utc[index])
        self.hover.setText(
            f"{_utc_text(t)}  Q={_quality_name(trajectory.quality[index])}  "
            f"sigma_h={trajectory.sigma_h[index]:.3f} m  sigma_v={trajectory.sigma_v[index]:.3f} m  "
            f"heading={data.heading_true_deg[index]:.1f} deg  speed={data.speed_mps[index]:.1f} m/s")
        e0, n0 = self.origin
        self.plan_marker.setData([data.easting[index] - e0], [data.northing[index] - n0])
        for line in self.cursor_lines:
            line.setPos(t)

    def prepare_screenshot(self) -> None:
        if self.data is not None:
            self.show_epoch(len(self.data.trajectory) // 2)
