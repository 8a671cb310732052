"""Survey panel, the first step of a new project: the survey's videos, TeslaCam folders and frame folders, its
GNSS trajectory and its rig. It lists each clip with its camera, length and UTC span, proposes the time source
the clips' clocks support, and shows the sync: every clip's span over the trajectory's, and whether it is covered.
"""
from __future__ import annotations

import html
from pathlib import Path

import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractItemView, QComboBox, QFileDialog, QFormLayout, QHBoxLayout, QHeaderView, QLabel, QLineEdit,
    QPushButton, QSplitter, QTableView, QVBoxLayout, QWidget)

from app.widgets.qt_plot import QtPlotWidget
from app.models.qt_table_model import Column, QtRecordTableModel
from app.models.survey_data import TIME_SOURCE_TEXT, SurveyOverview, survey_overview
from app.panels.qt_panel import QtPanel
from core.errors import GeorigInputError
from core.project import SetRig, SetSetting
from core.fileio.kinds import IMAGE_SUFFIXES
from core.project.survey import SurveyClip, scan_survey
from core.timing import TIME_SOURCES
from core.timing.utc import iso_utc_ms

OVERVIEW_KEY = "survey overview"


def _clock(t: float | None) -> str:
    return "" if t is None else iso_utc_ms(t)[11:]


class QtSurveyPanel(QtPanel):
    name = "survey"
    title = "Survey"

    def __init__(self, context, parent=None):
        super().__init__(context, parent)
        self.clips: list[SurveyClip] = []
        self.overview: SurveyOverview | None = None

        add_videos = QPushButton("Add videos...")
        add_videos.clicked.connect(self._choose_videos)
        add_folder = QPushButton("Add folder (TeslaCam, videos or frames)...")
        add_folder.clicked.connect(self._choose_folder)
        remove = QPushButton("Remove clip")
        remove.clicked.connect(self._remove_clip)
        trajectory = QPushButton("Trajectory...")
        trajectory.clicked.connect(self._choose_trajectory)
        self.rig_button = QPushButton("Rig...")
        self.rig_button.setObjectName("survey_rig")
        self.rig_button.setToolTip("Lever arm, boresight and clock offset of each camera")
        self.rig_button.clicked.connect(self.edit_rig)
        buttons = QHBoxLayout()
        for button in (add_videos, add_folder, remove, trajectory, self.rig_button):
            buttons.addWidget(button)
        buttons.addStretch(1)

        self.files_label = QLabel("")
        self.files_label.setObjectName("survey_files")
        self.files_label.setWordWrap(True)
        self.clip_model = QtRecordTableModel([
            Column("camera", lambda r: r.clip.camera), Column("clip", lambda r: r.clip.path.name),
            Column("frames", lambda r: r.frames), Column("length (s)", lambda r: r.duration_s, "{:.2f}"),
            Column("size", lambda r: r.size), Column("start (UTC)", lambda r: _clock(r.start_utc)),
            Column("end (UTC)", lambda r: _clock(r.end_utc)),
            Column("GNSS", lambda r: {True: "covered", False: "NOT covered", None: ""}[r.covered]),
            Column("note", lambda r: r.problem)],
            lambda: self.overview.rows if self.overview else [],
            status=lambda r: "REJECTED" if r.covered is False or (r.problem and r.clip.kind == "video") else "OK")
        self.clip_table = QTableView()
        self.clip_table.setObjectName("survey_clips")
        self.clip_table.setModel(self.clip_model)
        self.clip_table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.clip_table.verticalHeader().setVisible(False)
        self.clip_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.clip_table.horizontalHeader().setStretchLastSection(True)

        self.source = QComboBox()
        self.source.setObjectName("survey_time_source")
        for name in TIME_SOURCES:
            self.source.addItem(f"{name}: {TIME_SOURCE_TEXT.get(name, name)}", name)
        self.source.activated.connect(lambda _: self._set("time_source", self.source.currentData()))
        self.proposal = QLabel("")
        self.proposal.setObjectName("survey_proposal")
        self.proposal.setWordWrap(True)
        self.use_proposal = QPushButton("Use the proposed source")
        self.use_proposal.clicked.connect(self.accept_proposal)
        self.zone = QLineEdit()
        self.zone.setPlaceholderText("time zone of TeslaCam names, e.g. America/New_York")
        self.zone.editingFinished.connect(lambda: self._set("time_zone", self.zone.text().strip()))
        self.manual = QLineEdit()
        self.manual.setPlaceholderText("start of the first clip, ISO 8601 UTC (manual source)")
        self.manual.editingFinished.connect(lambda: self._set("start", self.manual.text().strip()))
        self.sync = QLabel("")
        self.sync.setObjectName("survey_sync")
        self.sync.setWordWrap(True)
        self.sync.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        source_row = QHBoxLayout()
        source_row.addWidget(self.source, 1)
        source_row.addWidget(self.use_proposal)
        form = QFormLayout()
        form.addRow("time source", source_row)
        form.addRow("", self.proposal)
        form.addRow("time zone", self.zone)
        form.addRow("manual start", self.manual)
        self.rig_label = QLabel("")
        self.rig_label.setObjectName("survey_rig_label")
        self.rig_label.setWordWrap(True)

        self.timeline = QtPlotWidget(title="Sync: GNSS span (grey), clips (blue; red: not covered)",
                                      axisItems={"bottom": pg.DateAxisItem(orientation="bottom", utcOffset=0)})
        self.timeline.setMouseEnabled(y=False)
        self.timeline.showGrid(x=True, alpha=0.3)

        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addWidget(self.files_label)
        left_layout.addWidget(self.clip_table, 1)
        left_layout.addLayout(form)
        left_layout.addWidget(self.rig_label)
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addWidget(self.timeline, 1)
        right_layout.addWidget(self.sync)
        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(left)
        splitter.addWidget(right)
        splitter.setSizes([640, 520])
        layout = QVBoxLayout(self)
        layout.addLayout(buttons)
        layout.addWidget(splitter, 1)

    # --- settings -------------------------------------------------------------------------------------------
    def _set(self, name: str, value) -> None:
        if self.project.get_setting("export", name) != value:
            self.context.push(SetSetting("export", name, value))

    def accept_proposal(self) -> None:
        if self.overview is not None:
            self._set("time_source", self.overview.proposed_source)

    # --- files ----------------------------------------------------------------------------------------------
    def _choose_videos(self) -> None:
        files, _ = QFileDialog.getOpenFileNames(self, "The survey's videos", "",
                                                "Videos (*.mp4 *.mov *.mkv *.avi *.m4v);;All (*)")
        if files:
            self.add_paths([Path(f) for f in files])

    def _choose_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "A TeslaCam folder, a folder of videos or of frames")
        if folder:
            self.add_paths([Path(folder)])

    def add_paths(self, paths: list[Path]) -> None:
        """Add videos and folders (sorted by a job): videos become the export's clips, frame folders frames to
        click."""
        self.context.jobs.start("Looking through the survey's files", scan_survey, list(paths), key="survey scan",
                                on_done=self._add_scan)

    def _add_scan(self, scan) -> None:
        videos = list(self.project.export.videos)
        videos += [v for v in scan.export_sources if v not in videos]  # videos and folders of JPEG stills
        if videos != self.project.export.videos:
            self.context.push(SetSetting("export", "videos", videos))
        frames = [c for c in scan.clips if c.kind == "frames"]
        if frames:
            images = list(self.project.control_points.images)
            for clip in frames:
                images += [p for p in sorted(clip.path.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES
                           and p not in images]
            self.context.push(SetSetting("control_points", "images", images))
        for warning in scan.warnings:
            self.context.status.emit(warning)

    def _remove_clip(self) -> None:
        row = self.clip_table.currentIndex().row()
        record = self.clip_model.row_object(row)
        if record is not None and record.clip.path in self.project.export.videos:  # a video or a folder of stills
            self.context.push(SetSetting("export", "videos",
                                         [v for v in self.project.export.videos if v != record.clip.path]))

    def _choose_trajectory(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "The survey's GNSS trajectory", "",
                                              "Trajectories (*.pos *.nmea *.log *.txt *.gpx *.csv);;All files (*)")
        if path:
            self.context.push(SetSetting("trajectory", "path", Path(path)))

    # --- rig --------------------------------------------------------------------------------------------------
    def edit_rig(self) -> None:
        """Open the rig editor on the project's rig, or on a new one with a camera per camera of the clips."""
        from app.panels.qt_rig_editor import QtRigEditor, new_rig
        from core.rig import Rig

        rig = None
        if self.project.rig is not None:
            try:
                rig = Rig.load(self.project.rig)
            except GeorigInputError as exc:
                self.context.show_error("Cannot open the rig", exc)
        cameras = list(dict.fromkeys(c.camera for c in self.clips if c.kind == "video")) or ["front"]
        if rig is None:
            rig = new_rig(cameras)
        else:
            for name in cameras:
                if name not in rig.names:
                    rig.cameras.append(new_rig([name]).cameras[0])
        default = self.project.rig or (self.project.path.parent / "rig.json" if self.project.path else None)
        editor = QtRigEditor(rig, default, self)
        editor.accepted.connect(lambda: self._rig_saved(editor.saved_path))
        self.rig_editor = editor
        editor.open()

    def _rig_saved(self, path: Path | None) -> None:
        if path is None:
            return
        if self.project.rig != path:
            self.context.push(SetRig(path))
        else:
            self.project.notify("rig")   # same file, new values: whoever shows the rig reloads it
        self._show_rig()

    def _show_rig(self) -> None:
        from core.rig import Rig, rig_problems

        if self.project.rig is None:
            self.rig_label.setText("<b>Rig</b>: none yet. <b>Rig...</b> sets each camera's lever arm, boresight "
                                   "and clock offset (needed to export).")
            return
        try:
            rig = Rig.load(self.project.rig)
        except GeorigInputError as exc:
            self.rig_label.setText(f"<span style='color:#b00'>{html.escape(exc.one_line())}</span>")
            return
        problems = rig_problems(rig)
        state = ("<span style='color:#0a8a0a'>complete</span>" if not problems else
                 "<span style='color:#b00'>" + html.escape("; ".join(problems)) + "</span>")
        self.rig_label.setText(f"<b>Rig</b> {html.escape(self.project.rig.name)}: cameras "
                               f"{html.escape(', '.join(rig.names))}; {state}")

    # --- project ----------------------------------------------------------------------------------------------
    def on_project_replaced(self) -> None:
        self.overview, self.clips = None, []
        self.clip_model.refresh()
        self._clear_timeline()
        self.sync.setText("")
        self.reload()

    def on_project_changed(self, topic: str) -> None:
        if topic in ("export.videos", "export.time_source", "export.time_zone", "export.start", "export.end",
                     "export.time_offset_s", "trajectory.path", "trajectory.gnss_time", "control_points.images"):
            self.reload()
        elif topic == "rig":
            self._show_rig()

    def reload(self) -> None:
        project = self.project
        ex = project.export
        self.source.setCurrentIndex(max(self.source.findData(ex.time_source), 0))
        self.zone.setText(ex.time_zone)
        self.manual.setText(ex.start if ex.time_source == "manual" else "")
        # folders of frames that are not an export's; a folder gone since (moved, deleted) is the control-point
        # panel's to report: here it made the whole overview fail, the survey's clips too
        folders = sorted({p.parent for p in project.control_points.images
                          if p.parent.is_dir() and not (p.parent / "frames.csv").exists()})
        self._show_rig()
        if not (ex.videos or folders):
            self.clips, self.overview = [], None
            self.clip_model.refresh()
            self._clear_timeline()
            self.proposal.setText("")
            self._show_files()
            return
        self.context.jobs.start("Probing the survey's clips", survey_overview, list(ex.videos) + folders,
                                project.trajectory.path, project.trajectory.gnss_time, ex.time_source, ex.time_zone,
                                ex.start, ex.end, ex.time_offset_s, key=OVERVIEW_KEY, on_done=self.show_overview)

    def _show_files(self) -> None:
        trajectory = self.project.trajectory.path
        cameras = ", ".join(dict.fromkeys(c.camera for c in self.clips))
        self.files_label.setText(
            f"<b>{len(self.clips)} clip(s)</b> of camera(s) {html.escape(cameras) or '-'}; "
            f"trajectory: <b>{html.escape(trajectory.name) if trajectory else 'none yet'}</b>"
            if self.clips or trajectory else
            "A new survey: add its videos (or a TeslaCam folder, or folders of frames) and its GNSS trajectory.")

    def show_overview(self, overview: SurveyOverview) -> None:
        self.overview = overview
        self.clips = overview.clips
        self._show_files()
        self.clip_model.refresh()
        ex = self.project.export
        same = overview.proposal_in_use(ex.time_source)
        self.proposal.setText(f"Proposed: <b>{overview.proposed_source}</b> ({html.escape(overview.proposed_reason)})"
                              + (" - in use." if same else ""))
        self.use_proposal.setEnabled(not same)
        self._draw_timeline(overview)
        timed = [r for r in overview.rows if r.start_utc is not None]
        lines = []
        if overview.gnss_span is not None:
            lines.append(f"GNSS {iso_utc_ms(overview.gnss_span[0])} to {_clock(overview.gnss_span[1])}")
            covered = sum(1 for r in timed if r.covered)
            verdict = ("<b style='color:#0a8a0a'>every clip is inside the GNSS span</b>" if timed and covered == len(timed)
                       else f"<b style='color:#c00'>{len(timed) - covered} of {len(timed)} clip(s) outside the GNSS "
                            "span: check the time source, time zone and offset</b>")
            lines.append(verdict)
        else:
            lines.append("No trajectory yet: add one to see whether it covers the clips.")
        lines += [f"<span style='color:#b36b00'>{html.escape(w)}</span>" for w in overview.warnings[:4]]
        self.sync.setText("<br>".join(lines))

    def _clear_timeline(self) -> None:
        """An empty sync plot without numbers: its axes read 0..1 and "00.250" (a quarter second after 1970)."""
        self.timeline.clear()
        for side in ("bottom", "left"):
            self.timeline.getAxis(side).setStyle(showValues=False)
        self.timeline.getAxis("left").setTicks(None)

    def _draw_timeline(self, overview: SurveyOverview) -> None:
        self.timeline.clear()
        for side in ("bottom", "left"):
            self.timeline.getAxis(side).setStyle(showValues=True)
        timed = [r for r in overview.rows if r.start_utc is not None]
        ticks = [(0, "GNSS")]
        if overview.gnss_span is not None:
            self.timeline.addItem(pg.BarGraphItem(x0=[overview.gnss_span[0]], x1=[overview.gnss_span[1]], y=[0],
                                                  height=0.6, brush=(160, 160, 160), pen=None))
        for index, row in enumerate(timed, start=1):
            brush = (45, 108, 223) if row.covered is not False else (220, 40, 40)
            self.timeline.addItem(pg.BarGraphItem(x0=[row.start_utc], x1=[row.end_utc], y=[index], height=0.6,
                                                  brush=brush, pen=None))
            ticks.append((index, f"{row.clip.camera}: {row.clip.path.name}"[:28]))
        self.timeline.getAxis("left").setTicks([ticks])
        self.timeline.setYRange(-0.7, len(timed) + 0.7)

    def prepare_screenshot(self) -> None:
        self.clip_table.resizeColumnsToContents()
