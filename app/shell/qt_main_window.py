"""The main window: a workflow sidebar over the five panels, File/Edit menus, recent projects, status bar."""
from __future__ import annotations

import importlib
from pathlib import Path

from PySide6.QtCore import QSize, Signal
from PySide6.QtGui import QAction, QCloseEvent, QGuiApplication, QIcon, QKeySequence
from PySide6.QtWidgets import (
    QFileDialog, QHBoxLayout, QLabel, QListWidget, QListWidgetItem, QMainWindow, QMessageBox, QStackedWidget,
    QVBoxLayout, QWidget)

from app.shell.qt_context import QtAppContext
from app.widgets.qt_job_bar import QtJobBar
from app.shell.qt_settings import GEOMETRY_KEY, add_recent_project, app_settings, recent_projects
from app.shell.resources import icon_path
from core.errors import GeorigInputError
from core.project import PROJECT_SUFFIX, Project, load_project, save_project

PROJECT_FILTER = f"Georig projects (*{PROJECT_SUFFIX})"
DEFAULT_SIZE = (1440, 900)   # the window's size where the screen has room for it
SCREEN_MARGIN_PX = 40        # kept free around a window sized to a smaller screen
# (name, sidebar title, module, class) of the workflow steps, in order
PANELS = (("survey", "Survey", "app.panels.qt_survey_panel", "QtSurveyPanel"),
          ("calibration", "Calibration", "app.panels.qt_calibration_panel", "QtCalibrationPanel"),
          ("control_points", "Control points", "app.panels.qt_control_points_panel", "QtControlPointsPanel"),
          ("trajectory", "Trajectory", "app.panels.qt_trajectory_panel", "QtTrajectoryPanel"),
          ("export", "Export", "app.panels.qt_export_panel", "QtExportPanel"))


class QtMainWindow(QMainWindow):
    project_opened = Signal(str)

    def __init__(self, context: QtAppContext | None = None):
        super().__init__()
        self.context = context or QtAppContext(self)
        self.context.dialog_parent = self
        self.settings = app_settings()
        self.setWindowTitle("Georig")
        self.setWindowIcon(QIcon(str(icon_path())))
        self._panels: dict[str, object] = {}
        self._pages: dict[str, QWidget] = {}

        self.sidebar = QListWidget()
        self.sidebar.setObjectName("workflow_sidebar")
        self.sidebar.setIconSize(QSize(20, 20))
        self.sidebar.setFixedWidth(190)
        self.sidebar.setStyleSheet(
            "QListWidget { font-size: 14px; border: none; background: palette(window); }"
            "QListWidget::item { padding: 12px 8px; }"
            "QListWidget::item:selected { background: #2d6cdf; color: white; border-radius: 4px; }")
        self.stack = QStackedWidget()
        for index, (name, title, _, _) in enumerate(PANELS):
            QListWidgetItem(f"{index + 1}  {title}", self.sidebar)
            page = QWidget()
            page_layout = QVBoxLayout(page)
            page_layout.setContentsMargins(0, 0, 0, 0)
            self._pages[name] = page
            self.stack.addWidget(page)
        self.sidebar.currentRowChanged.connect(self._on_step_chosen)
        self.sidebar.setCurrentRow(0)
        central = QWidget()
        layout = QHBoxLayout(central)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.sidebar)
        layout.addWidget(self.stack, 1)
        self.setCentralWidget(central)

        self.job_bar = QtJobBar(self.context.jobs)
        self.statusBar().addPermanentWidget(self.job_bar)
        self.project_label = QLabel("")
        self.statusBar().addWidget(self.project_label)
        self.context.status.connect(lambda text: self.statusBar().showMessage(text, 8000))
        self.context.undo_stack.cleanChanged.connect(self._update_title)
        self.context.project_replaced.connect(self._update_title)

        self._make_menus()
        geometry = self.settings.value(GEOMETRY_KEY)
        if geometry is None or not self.restoreGeometry(geometry):
            self.fit_to_screen()
        self._update_title()

    def fit_to_screen(self) -> None:
        """The default size: 1440x900 where the screen has room, else its available geometry (taskbar and
        panels excluded) less a margin, so the status bar and the verdicts stay on screen (1366x768 laptops)."""
        screen = self.screen() or QGuiApplication.primaryScreen()
        width, height = DEFAULT_SIZE
        if screen is not None:
            available = screen.availableGeometry()
            width = min(width, available.width() - SCREEN_MARGIN_PX)
            height = min(height, available.height() - SCREEN_MARGIN_PX)
            self.resize(width, height)
            frame = self.frameGeometry()
            frame.moveCenter(available.center())
            self.move(frame.topLeft())
        else:
            self.resize(width, height)

    # --- panels (built when first shown: start-up pays only for the first) ----------------------------------
    def _on_step_chosen(self, row: int) -> None:
        if 0 <= row < len(PANELS):
            self.panel(PANELS[row][0])
            self.stack.setCurrentIndex(row)

    def panel(self, name: str):
        """The panel `name`, built now if it has not been shown yet."""
        if name not in self._panels:
            spec = next((p for p in PANELS if p[0] == name), None)
            if spec is None:
                raise KeyError(name)
            module = importlib.import_module(spec[2])
            panel = getattr(module, spec[3])(self.context)
            self._pages[name].layout().addWidget(panel)
            self._panels[name] = panel
            panel.on_project_replaced()  # catch up with the project opened before it existed
        return self._panels[name]

    @property
    def panels(self) -> list:
        """Every panel, in workflow order (building those not shown yet)."""
        return [self.panel(name) for name, _, _, _ in PANELS]

    def show_panel(self, name: str) -> None:
        self.sidebar.setCurrentRow([p[0] for p in PANELS].index(name))

    # --- menus --------------------------------------------------------------------------------------------
    def _make_menus(self) -> None:
        file_menu = self.menuBar().addMenu("&File")
        self._action(file_menu, "&New project", self.new_project, QKeySequence.StandardKey.New)
        self._action(file_menu, "&Open project...", self.open_project_dialog, QKeySequence.StandardKey.Open)
        self.recent_menu = file_menu.addMenu("Open &recent")
        self._action(file_menu, "Open the &demo project", self.open_demo)
        file_menu.addSeparator()
        self._action(file_menu, "&Save", self.save_project, QKeySequence.StandardKey.Save)
        self._action(file_menu, "Save &as...", self.save_project_as, QKeySequence.StandardKey.SaveAs)
        file_menu.addSeparator()
        self._action(file_menu, "&Quit", self.close, QKeySequence.StandardKey.Quit)
        edit_menu = self.menuBar().addMenu("&Edit")
        undo = self.context.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.context.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcut(QKeySequence.StandardKey.Redo)
        edit_menu.addAction(undo)
        edit_menu.addAction(redo)
        self.undo_action, self.redo_action = undo, redo
        help_menu = self.menuBar().addMenu("&Help")
        self._action(help_menu, "&About Georig", self._about)
        self._refresh_recent_menu()

    def _action(self, menu, text, slot, shortcut=None) -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(shortcut)
        action.triggered.connect(slot)
        menu.addAction(action)
        return action

    def _refresh_recent_menu(self) -> None:
        self.recent_menu.clear()
        recent = recent_projects(self.settings)
        for path in recent:
            action = self.recent_menu.addAction(str(path))
            action.triggered.connect(lambda checked=False, p=path: self.open_project(p))
        self.recent_menu.setEnabled(bool(recent))

    def _about(self) -> None:
        QMessageBox.about(self, "About Georig", "Georig: calibration and georeferencing station for vehicle "
                                                "cameras.\nCheckerboard calibration, control points, GNSS sync, "
                                                "geotagged export for SfM software.")

    # --- project ------------------------------------------------------------------------------------------
    def _update_title(self, *args) -> None:
        project = self.context.project
        dirty = "" if self.context.undo_stack.isClean() else " *"
        where = str(project.path) if project.path else "not saved"
        self.setWindowTitle(f"{project.name}{dirty} - Georig")
        self.project_label.setText(f"Project: {project.name} ({where})")

    def new_project(self) -> None:
        """File > New: after Save / Discard / Cancel on unsaved changes, an empty project (every panel cleared)."""
        if self.confirm_unsaved("start a new project"):
            self.context.set_project(Project())
            self.show_panel(PANELS[0][0])

    def open_project_dialog(self) -> None:
        if not self.confirm_unsaved("open another project"):
            return
        path, _ = QFileDialog.getOpenFileName(self, "Open project", "", PROJECT_FILTER)
        if path:
            self.open_project(Path(path))

    def open_project(self, path: Path) -> bool:
        """Open a project file; on a bad file show the error and keep the current project as it was."""
        try:
            project = load_project(path)
        except GeorigInputError as exc:
            self.context.show_error("Cannot open the project", exc)
            return False
        self.context.set_project(project)
        add_recent_project(self.settings, project.path)
        self._refresh_recent_menu()
        self.project_opened.emit(str(project.path))
        self.context.status.emit(f"opened {project.path}")
        return True

    def open_demo(self) -> None:
        from app.shell.demo import open_demo_in_background

        open_demo_in_background(self)

    def save_project(self) -> bool:
        if self.context.project.path is None:
            return self.save_project_as()
        return self._save_to(self.context.project.path)

    def save_project_as(self) -> bool:
        path, _ = QFileDialog.getSaveFileName(self, "Save project", "", PROJECT_FILTER)
        return self._save_to(Path(path)) if path else False

    def _save_to(self, path: Path) -> bool:
        """Save to `path`; a project still called by the default name takes the file's name (the title said
        "Untitled" over a project saved as "day one.georig.json")."""
        project = self.context.project
        name = project.name
        if name == Project().name:
            project.name = Path(path).name.removesuffix(PROJECT_SUFFIX).removesuffix(".json") or name
        try:
            saved = save_project(project, path)
        except (GeorigInputError, OSError) as exc:
            project.name = name
            self.context.show_error("Cannot save the project", exc)
            return False
        self.context.undo_stack.setClean()
        add_recent_project(self.settings, saved)
        self._refresh_recent_menu()
        self._update_title()
        self.context.status.emit(f"saved {saved}")
        return True

    def confirm_unsaved(self, action: str) -> bool:
        """Ask Save / Discard / Cancel when the project has unsaved changes; True when `action` may go on (saved,
        or discarded on purpose), False on Cancel or a failed save. The dialog is `self.unsaved_dialog`."""
        if self.context.undo_stack.isClean():
            return True
        box = QMessageBox(QMessageBox.Icon.Warning, "Unsaved changes",
                          f"The project \"{self.context.project.name}\" has unsaved changes. Save them before you "
                          f"{action}?", QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
                          | QMessageBox.StandardButton.Cancel, self)
        box.setObjectName("georig_unsaved")
        box.setDefaultButton(QMessageBox.StandardButton.Save)
        box.setEscapeButton(QMessageBox.StandardButton.Cancel)
        self.unsaved_dialog = box
        answer = box.exec()
        if answer == QMessageBox.StandardButton.Save:
            return self.save_project()
        return answer == QMessageBox.StandardButton.Discard

    def closeEvent(self, event: QCloseEvent) -> None:
        """Ctrl+Q, File > Quit and the window's close button: Save / Discard / Cancel first."""
        if not self.confirm_unsaved("quit"):
            event.ignore()
            return
        self.context.jobs.cancel()
        self.context.jobs.wait(5000)
        self.context.jobs.shutdown()
        self.settings.setValue(GEOMETRY_KEY, self.saveGeometry())
        self.settings.sync()
        super().closeEvent(event)
