"""The export wizard (QWizard): videos and cameras -> time source and offset -> rate and range -> CRS and outputs
-> review (everything on one page; Next starts) -> run with progress and cancel -> summary with the numbers and
a button that opens the folder.

Every field is a project setting (`project.export`), changed through the undo stack; the run page starts the
core export through the job runner, so Cancel stops it at the next frame and leaves only whole files. The
checks each page shows (video probes, clip spans over the trajectory, frame counts) run as jobs on files read
once per version (`app.jobs.export_job.probe_cached`). The wizard is a page of the window that never goes away:
Finish starts it again from the first page (the last export stays on the right), Esc does nothing.
"""
from __future__ import annotations

import html
from dataclasses import replace
from pathlib import Path

from PySide6.QtCore import Qt, QUrl
from PySide6.QtGui import QDesktopServices
from PySide6.QtWidgets import (
    QCheckBox, QComboBox, QDoubleSpinBox, QFileDialog, QFormLayout, QHBoxLayout, QLabel, QLineEdit, QListWidget,
    QPlainTextEdit, QProgressBar, QPushButton, QSpinBox, QTextBrowser, QVBoxLayout, QWizard, QWizardPage)

from app.jobs import export_job
from app.models.survey_data import TIME_SOURCE_TEXT
from core.timing import TIME_SOURCES
from core.errors import GeorigInputError
from core.project import SetSetting



class _Page(QWizardPage):
    def __init__(self, wizard: "QtExportWizard", title: str, subtitle: str):
        super().__init__()
        self.w = wizard
        self.setTitle(title)
        self.setSubTitle(subtitle)

    @property
    def setup(self):
        return self.w.context.project.export

    def set(self, name: str, value) -> None:
        if self.w.context.project.get_setting("export", name) != value:
            self.w.context.push(SetSetting("export", name, value))


class VideosPage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "Videos and cameras", "The clips to export and the rig camera that took them.")
        self.videos = QListWidget()
        self.videos.setObjectName("export_videos")
        add = QPushButton("Add videos...")
        add.clicked.connect(self._add)
        remove = QPushButton("Remove")
        remove.clicked.connect(self._remove)
        self.rig_label = QLabel("")
        self.rig_label.setWordWrap(True)   # an unwrapped label widens the page, and Next moves
        rig = QPushButton("Rig file...")
        rig.clicked.connect(self._choose_rig)
        edit_rig = QPushButton("Edit rig...")
        edit_rig.clicked.connect(self._edit_rig)
        self.why = QLabel("")
        self.why.setObjectName("export_why")
        self.why.setWordWrap(True)
        self.camera = QComboBox()
        self.camera.activated.connect(lambda _: self.set("camera", self.camera.currentData() or ""))
        self.info = QLabel("")
        self.info.setWordWrap(True)
        buttons = QHBoxLayout()
        buttons.addWidget(add)
        buttons.addWidget(remove)
        buttons.addStretch(1)
        rig_row = QHBoxLayout()
        rig_row.addWidget(rig)
        rig_row.addWidget(edit_rig)
        rig_row.addWidget(self.rig_label, 1)
        form = QFormLayout()
        form.addRow("rig camera", self.camera)
        layout = QVBoxLayout(self)
        layout.addWidget(self.videos)
        layout.addLayout(buttons)
        layout.addLayout(rig_row)
        layout.addLayout(form)
        layout.addWidget(self.info)
        layout.addWidget(self.why)

    def initializePage(self) -> None:
        self.refresh()

    def refresh(self) -> None:
        self.videos.clear()
        self.videos.addItems([str(v) for v in self.setup.videos])
        rig_path = self.w.context.project.rig
        self.rig_label.setText(str(rig_path) if rig_path else "no rig file")
        self.camera.clear()
        self.camera.addItem("by file name (every rig camera)", "")
        names, problem = export_job.rig_camera_names(rig_path)
        for name in names:
            self.camera.addItem(name, name)
        index = self.camera.findData(self.setup.camera)
        self.camera.setCurrentIndex(max(index, 0))
        self.info.setText("reading the videos...")
        why = []
        if not self.setup.videos:
            why.append("add the survey's videos (here or in the Survey step)")
        if rig_path is None:
            why.append("set up the rig (lever arm, boresight) with Edit rig...")
        self.why.setText("<span style='color:#b00'>Next needs: " + "; ".join(why) + "</span>" if why else "")

        def shown(infos) -> None:
            self.info.setText("<br>".join(infos + ([f"<span style='color:#b00'>{html.escape(problem)}</span>"]
                                                   if problem else [])))

        self.w.context.jobs.start("Probing the videos", export_job.describe_videos, list(self.setup.videos),
                                  key="export videos", on_done=shown)
        self.completeChanged.emit()

    def isComplete(self) -> bool:
        return bool(self.setup.videos) and self.w.context.project.rig is not None

    def _edit_rig(self) -> None:
        survey = self.w.context.dialog_parent.panel("survey") if hasattr(self.w.context.dialog_parent, "panel") \
            else None
        if survey is not None:
            survey.edit_rig()
            survey.rig_editor.accepted.connect(self.refresh)

    def _add(self) -> None:
        files, _ = QFileDialog.getOpenFileNames(self, "Videos", "", "Videos (*.mp4 *.mov *.mkv *.avi *.m4v);;All (*)")
        if files:
            self.set("videos", list(self.setup.videos) + [Path(f) for f in files])
            self.refresh()

    def _remove(self) -> None:
        row = self.videos.currentRow()
        if row >= 0:
            videos = list(self.setup.videos)
            del videos[row]
            self.set("videos", videos)
            self.refresh()

    def _choose_rig(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Rig", "", "Rig (*.json)")
        if path:
            from core.project.commands import SetRig

            self.w.context.push(SetRig(Path(path)))
            self.refresh()


class TimePage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "Time source and offset",
                         "When each frame was taken, in UTC: frame PTS plus the clip start from the chosen source.")
        self.source = QComboBox()
        for name in TIME_SOURCES:
            self.source.addItem(f"{name}: {TIME_SOURCE_TEXT.get(name, name)}", name)
        self.source.activated.connect(self._on_source)
        # the items are sentences: the box takes the pane's width, not the longest item's (the popup shows them)
        self.source.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.source.setMinimumContentsLength(24)
        self.manual = QLineEdit()
        self.manual.setPlaceholderText("2024-06-12T15:30:00.000Z (start of the clip)")
        self.manual.editingFinished.connect(self._on_source)
        self.zone = QLineEdit()
        self.zone.setPlaceholderText("time zone of file-name times, e.g. America/New_York or -04:00")
        self.zone.editingFinished.connect(self._on_zone)
        self.interval = QDoubleSpinBox(minimum=0.0, maximum=3600.0, decimals=3, singleStep=0.5, suffix=" s")
        self.interval.setSpecialValueText("not given (stills timed by EXIF)")
        self.interval.setToolTip("folders of stills without times, with a manual start: seconds between images, "
                                 "in file-name order")
        self.interval.editingFinished.connect(lambda: self._on_interval())
        self.offset = QDoubleSpinBox(minimum=-3600.0, maximum=3600.0, decimals=3, singleStep=0.01, suffix=" s")
        self.offset.editingFinished.connect(self._on_offset)
        self.auto = QCheckBox("estimate each clip's offset from its telemetry")
        self.auto.setToolTip("from the clip's own telemetry: Tesla SEI speed and heading, GoPro GPMF or CAMM GNSS")
        self.auto.toggled.connect(self._on_auto)
        self.check = QLabel("")
        self.check.setWordWrap(True)
        self.check.setObjectName("export_time_check")
        self.sync = QLabel("")
        self.sync.setWordWrap(True)
        self.sync.setObjectName("export_sync")
        form = QFormLayout(self)
        form.addRow("time source", self.source)
        form.addRow("manual start", self.manual)
        form.addRow("time zone", self.zone)
        form.addRow("stills interval", self.interval)
        form.addRow("clock offset", self.offset)
        form.addRow("", self.auto)
        form.addRow(self.check)
        form.addRow(self.sync)

    def initializePage(self) -> None:
        self.source.setCurrentIndex(max(self.source.findData(self.setup.time_source), 0))
        self.offset.setValue(self.setup.time_offset_s)
        self.zone.setText(self.setup.time_zone)
        self.interval.setValue(self.setup.still_interval_s)
        self.auto.setChecked(self.setup.time_offset_auto)
        self.offset.setEnabled(not self.setup.time_offset_auto)
        self._update_check()
        self._update_sync()

    def _on_interval(self) -> None:
        self.set("still_interval_s", self.interval.value())
        self._update_check()

    def _on_zone(self) -> None:
        self.set("time_zone", self.zone.text().strip())
        self._update_check()
        self._update_sync()

    def _on_offset(self) -> None:
        self.set("time_offset_s", self.offset.value())
        self._update_check()

    def _on_auto(self, on: bool) -> None:
        self.set("time_offset_auto", bool(on))
        self.offset.setEnabled(not on)
        self._update_sync()

    def _on_source(self, *args) -> None:
        self.set("time_source", self.source.currentData())
        if self.source.currentData() == "manual":
            self.set("start", self.manual.text().strip())
        self._update_check()
        self._update_sync()

    def _update_check(self) -> None:
        project = self.w.context.project
        self.check.setText("checking each clip's time span against the trajectory...")
        self.w.context.jobs.start("Checking the clip times", export_job.timing_report, replace(project.export),
                                  project.trajectory.path, project.trajectory.gnss_time, key="export timing",
                                  on_done=self.check.setText)

    def _update_sync(self) -> None:
        """With the automatic offset: each clip's sync (offset, 1-sigma, method, verdict), from a job."""
        from app.models.trajectory_data import sync_clips

        project = self.w.context.project
        ex = self.setup
        if not ex.time_offset_auto or not ex.videos or project.trajectory.path is None:
            self.sync.setText("")
            return
        self.sync.setText("Clock sync per clip: measuring (car SEI speed and heading against the GNSS)...")
        self.w.context.jobs.start("Checking the clock sync", sync_clips, project.trajectory.path,
                                  project.trajectory.gnss_time, list(ex.videos), ex.time_source, ex.time_zone,
                                  ex.start, ex.end, ex.crs, key="export sync", on_done=self._show_sync,
                                  on_failed=lambda exc: self.sync.setText(f"Clock sync not measured: {exc}"))

    def _show_sync(self, items) -> None:
        from app.widgets.qt_sync_view import sync_text

        self.sync.setText("<b>Clock sync per clip</b> (seconds to add to the time source's frame times; the "
                          "export measures it again as it runs):<br>"
                          + "<br>".join(sync_text(item) for item in items))


class RatePage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "Rate and range", "How many frames per second to keep, and which part of the drive.")
        self.fps = QDoubleSpinBox(minimum=0.01, maximum=120.0, decimals=2, suffix=" frames/s")
        self.fps.editingFinished.connect(lambda: self._changed("fps", self.fps.value()))
        self.start = QLineEdit()
        self.start.setPlaceholderText("from the start of each video (or ISO 8601 UTC)")
        self.start.editingFinished.connect(lambda: self._changed("start", self.start.text().strip()))
        self.end = QLineEdit()
        self.end.setPlaceholderText("to the end of each video (or ISO 8601 UTC)")
        self.end.editingFinished.connect(lambda: self._changed("end", self.end.text().strip()))
        self.count = QLabel("")
        self.count.setWordWrap(True)   # an unwrapped label widens the page, and Next moves
        form = QFormLayout(self)
        form.addRow("rate", self.fps)
        form.addRow("start", self.start)
        form.addRow("end", self.end)
        form.addRow(self.count)

    def initializePage(self) -> None:
        self.fps.setValue(self.setup.fps)
        self.start.setText(self.setup.start if self.setup.time_source != "manual" else "")
        self.end.setText(self.setup.end)
        self._update()

    def _changed(self, name, value) -> None:
        self.set(name, value)
        self._update()

    def _update(self) -> None:
        ex = self.setup
        self.w.context.jobs.start("Counting the frames", export_job.frame_count_report, list(ex.videos), ex.fps,
                                  key="export count", on_done=self.count.setText)


class OutputPage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "CRS and outputs",
                         "Geotags (EXIF GPS, Pix4D XMP), frames.csv and sidecars for Pix4D, Metashape, OpenDroneMap.")
        self.crs = QLineEdit()
        self.crs.setPlaceholderText("EPSG code; empty: the UTM zone of the trajectory")
        self.crs.editingFinished.connect(lambda: self.set("crs", self.crs.text().strip()))
        self.undistort = QCheckBox("write undistorted frames (pinhole, same K)")
        self.undistort.toggled.connect(lambda on: self.set("undistort", bool(on)))
        self.quality = QSpinBox(minimum=50, maximum=100)
        self.quality.editingFinished.connect(lambda: self.set("jpeg_quality", self.quality.value()))
        self.folder = QLineEdit()
        self.folder.setObjectName("export_folder")
        self.folder.editingFinished.connect(self._on_folder)
        browse = QPushButton("Folder...")
        browse.clicked.connect(self._browse)
        self.overwrite = QCheckBox("write into a folder that already holds files")
        self.overwrite.toggled.connect(lambda on: self.set("overwrite", bool(on)))
        self.scheduler = QLineEdit()  # the same export on Dask workers (core.export.distributed)
        self.scheduler.setObjectName("export_scheduler")
        self.scheduler.setPlaceholderText("empty: this computer; 'local' (its cores) or tcp://HOST:8786")
        self.scheduler.editingFinished.connect(lambda: self.set("scheduler", self.scheduler.text().strip()))
        self.note = QLabel("Every JPEG carries EXIF GPS (camera centre with its height above EGM96, UTC with "
                           "milliseconds, direction, accuracy, the calibrated focal length) and the Pix4D XMP "
                           "accuracies; frames.csv, geo.txt (OpenDroneMap), PIX4Dmatic / PIX4Dmapper, Metashape, "
                           "COLMAP and OpenSfM files and an import guide (IMPORT.md) are written beside them.")
        self.note.setWordWrap(True)
        folder_row = QHBoxLayout()
        folder_row.addWidget(self.folder, 1)
        folder_row.addWidget(browse)
        form = QFormLayout(self)
        form.addRow("CRS", self.crs)
        form.addRow("JPEG quality", self.quality)
        form.addRow("", self.undistort)
        form.addRow("output folder", folder_row)
        form.addRow("", self.overwrite)
        form.addRow("Dask scheduler", self.scheduler)
        form.addRow(self.note)

    def initializePage(self) -> None:
        self.crs.setText(self.setup.crs)
        self.undistort.setChecked(self.setup.undistort)
        self.quality.setValue(self.setup.jpeg_quality)
        self.folder.setText(str(self.setup.output_dir) if self.setup.output_dir else "")
        self.overwrite.setChecked(self.setup.overwrite)
        self.scheduler.setText(self.setup.scheduler)

    def _on_folder(self) -> None:
        text = self.folder.text().strip()
        self.set("output_dir", Path(text) if text else None)
        self.completeChanged.emit()

    def _browse(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Output folder")
        if path:
            self.folder.setText(path)
            self._on_folder()

    def isComplete(self) -> bool:
        return self.setup.output_dir is not None


class ReviewPage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "Review", "Everything the export will use. Next starts it; Back changes a setting.")
        self.text = QTextBrowser()
        self.text.setObjectName("export_review")
        layout = QVBoxLayout(self)
        layout.addWidget(self.text, 1)
        self.ready = False

    def initializePage(self) -> None:
        project = self.w.context.project
        self.ready = export_job.preflight(project) is None
        self.text.setHtml(export_job.review_html(project))
        self.setButtonText(QWizard.WizardButton.NextButton, "Start the export")
        self.completeChanged.emit()

    def isComplete(self) -> bool:
        return self.ready


class RunPage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "Export", "Decoding, tagging and writing the frames. Cancel stops at the next frame.")
        self.bar = QProgressBar()
        self.bar.setObjectName("export_progress")
        self.label = QLabel("")
        self.label.setWordWrap(True)   # an unwrapped label widens the page, and Next moves
        self.cancel = QPushButton("Cancel")
        self.cancel.setObjectName("export_cancel")
        self.cancel.clicked.connect(self._cancel)
        self.log = QPlainTextEdit()
        self.log.setReadOnly(True)
        row = QHBoxLayout()
        row.addWidget(self.bar, 1)
        row.addWidget(self.cancel)
        layout = QVBoxLayout(self)
        layout.addWidget(self.label)
        layout.addLayout(row)
        layout.addWidget(self.log, 1)
        self.job = None
        self.outcome = None
        self.state = "idle"   # idle, running, done, cancelled, failed

    def initializePage(self) -> None:
        self.start()

    def start(self) -> None:
        self.outcome, self.state = None, "running"
        self.log.clear()
        self.bar.setRange(0, 0)
        self.cancel.setEnabled(True)
        self.label.setText("starting")
        try:
            request = export_job.request_from(self.w.context.project)
        except GeorigInputError as exc:
            self.w.context.show_error("Cannot export", exc)
            self._failed(exc)
            return
        self.job = self.w.context.jobs.start("Export", export_job.run_export, request, key="export",
                                             on_done=self._done, on_failed=self._failed)
        self.job.signals.progress.connect(self._progress)
        self.job.signals.warning.connect(lambda text: self.log.appendPlainText(f"warning: {text}"))
        self.job.signals.cancelled.connect(self._cancelled)
        self._hold_back(True)

    def _hold_back(self, running: bool) -> None:
        """No Back while the export runs: Back then Start began a second export into the same staging folder
        (named after the process) while the first was still stopping. QWizard disables Back after a commit page."""
        self.w.review_page.setCommitPage(running)
        self.completeChanged.emit()

    def _progress(self, done: int, total: int, label: str) -> None:
        self.label.setText(label)
        if total > 0:
            self.bar.setRange(0, total)
            self.bar.setValue(done)

    def _cancel(self) -> None:
        if self.job is not None:
            self.job.token.cancel()
            self.label.setText("cancelling...")

    def _done(self, outcome) -> None:
        self.outcome, self.state = outcome, "done"
        self.bar.setRange(0, 1)
        self.bar.setValue(1)
        self.cancel.setEnabled(False)
        self.label.setText(f"done: {outcome.frames_written} frames written")
        self._hold_back(False)
        self.w.export_finished(outcome)

    def _failed(self, exc) -> None:
        self.state = "failed"
        self.bar.setRange(0, 1)
        self.bar.setValue(0)   # a failed export leaves nothing behind: not "100 %" of the step that failed
        self.cancel.setEnabled(False)
        self.label.setText("failed (see the message)")
        self.log.appendPlainText(f"error: {exc}")
        self._hold_back(False)

    def _cancelled(self) -> None:
        self.state = "cancelled"
        self.cancel.setEnabled(False)
        self.label.setText("cancelled: the frames written so far are whole; nothing half-written is left")
        self._hold_back(False)

    def isComplete(self) -> bool:
        return self.state == "done"


class SummaryPage(_Page):
    def __init__(self, wizard):
        super().__init__(wizard, "Summary", "What was written, what was skipped and why, the accuracy to expect.")
        self.text = QTextBrowser()
        self.text.setObjectName("export_summary")
        self.text.setOpenExternalLinks(True)  # the import guide's link opens in the desktop's viewer
        self.open_button = QPushButton("Open the output folder")
        self.open_button.clicked.connect(self._open)
        layout = QVBoxLayout(self)
        layout.addWidget(self.text, 1)
        layout.addWidget(self.open_button, 0, Qt.AlignmentFlag.AlignLeft)

    def initializePage(self) -> None:
        outcome = self.w.run_page.outcome
        self.text.setHtml(export_job.summary_html(outcome) if outcome is not None else "")

    def _open(self) -> None:
        outcome = self.w.run_page.outcome
        if outcome is not None:
            QDesktopServices.openUrl(QUrl.fromLocalFile(str(outcome.outdir)))


class QtExportWizard(QWizard):
    def __init__(self, context, parent=None, on_finished=None):
        super().__init__(parent)
        self.context = context
        self.on_finished = on_finished
        self.setWindowTitle("Export geotagged frames")
        self.setWizardStyle(QWizard.WizardStyle.ClassicStyle)
        self.setOption(QWizard.WizardOption.NoBackButtonOnLastPage, False)
        self.setOption(QWizard.WizardOption.NoCancelButton, True)
        self.videos_page = VideosPage(self)
        self.time_page = TimePage(self)
        self.rate_page = RatePage(self)
        self.output_page = OutputPage(self)
        self.review_page = ReviewPage(self)
        self.run_page = RunPage(self)
        self.summary_page = SummaryPage(self)
        for page in (self.videos_page, self.time_page, self.rate_page, self.output_page, self.review_page,
                     self.run_page, self.summary_page):
            self.addPage(page)
        self.setButtonText(QWizard.WizardButton.FinishButton, "Done: start again")

    def done(self, result: int) -> None:
        """Finish: back to the first page for the next export, instead of hiding (the wizard is a page of the
        window; the last export stays shown beside it)."""
        if self.currentPage() is self.run_page and self.run_page.state == "running":
            return
        self.restart()

    def reject(self) -> None:
        """Esc: nothing (closing would leave the page empty for the rest of the session)."""

    def export_finished(self, outcome) -> None:
        if self.on_finished is not None:
            self.on_finished(outcome)

    def validateCurrentPage(self) -> bool:
        if self.currentPage() is self.output_page:
            problem = export_job.preflight(self.context.project)
            if problem is not None:
                self.context.show_error("Cannot export yet", problem)
                return False
        return super().validateCurrentPage()
