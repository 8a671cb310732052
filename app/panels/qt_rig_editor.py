"""The rig editor: per camera its calibration file, lever arm (m), boresight (deg) and clock offset (ms), with the
car sketched from above and from the side, checked as it is typed (`core.rig.rig_problems`), saved to rig.json.

`QtRigSolveReview` shows what a rig solve found beside the values in use, with their 1-sigma, and lets the user
accept the solved rig or keep the current one.
"""
from __future__ import annotations

import copy
import html
from pathlib import Path

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QDialog, QDialogButtonBox, QFileDialog, QHBoxLayout, QHeaderView, QLabel, QMessageBox, QPushButton,
    QTableWidget, QTableWidgetItem, QVBoxLayout)

from app.widgets.qt_rig_sketch import QtRigSketch
from core.errors import GeorigInputError
from core.rig import Rig, RigCamera, rig_problems

# (header, getter, setter) of the numeric columns; values shown in the column's unit
NUMBER_COLUMNS = (
    ("lever x fwd (m)", lambda c: c.lever_arm_m[0], lambda c, v: c.lever_arm_m.__setitem__(0, v)),
    ("lever y left (m)", lambda c: c.lever_arm_m[1], lambda c, v: c.lever_arm_m.__setitem__(1, v)),
    ("lever z up (m)", lambda c: c.lever_arm_m[2], lambda c, v: c.lever_arm_m.__setitem__(2, v)),
    ("yaw (deg)", lambda c: c.boresight_deg["yaw"], lambda c, v: c.boresight_deg.__setitem__("yaw", v)),
    ("pitch (deg)", lambda c: c.boresight_deg["pitch"], lambda c, v: c.boresight_deg.__setitem__("pitch", v)),
    ("roll (deg)", lambda c: c.boresight_deg["roll"], lambda c, v: c.boresight_deg.__setitem__("roll", v)),
    ("clock offset (ms)", lambda c: 1000.0 * c.time_offset_s, lambda c, v: setattr(c, "time_offset_s", v / 1000.0)),
)
NAME_COLUMN, CALIBRATION_COLUMN, FIRST_NUMBER_COLUMN = 0, 1, 2
BAD_CELL = QColor(255, 205, 205)


def new_rig(camera_names: list[str]) -> Rig:
    """A rig with one camera per name, every value zero and no calibration yet (the editor fills them in)."""
    return Rig(cameras=[RigCamera(name=name) for name in camera_names])


class QtRigEditor(QDialog):
    """Edit a copy of `rig`; `saved_path` is set when Save wrote it."""

    def __init__(self, rig: Rig, default_path: Path | None, parent=None):
        super().__init__(parent)
        self.setObjectName("georig_rig_editor")
        self.setWindowTitle("Rig: cameras, lever arms, boresights, clock offsets")
        self.rig = copy.deepcopy(rig)
        self.default_path = default_path
        self.saved_path: Path | None = None
        self.edited = False          # anything typed, added, removed or chosen since the editor opened
        self.discard_dialog: QMessageBox | None = None
        self._bad_cells: set[tuple[int, int]] = set()
        self.table = QTableWidget(0, FIRST_NUMBER_COLUMN + len(NUMBER_COLUMNS))
        self.table.setObjectName("rig_table")
        self.table.setHorizontalHeaderLabels(["camera", "calibration"] + [c[0] for c in NUMBER_COLUMNS])
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        self.table.verticalHeader().setVisible(False)
        self.table.itemChanged.connect(self._on_item_changed)
        self.sketch = QtRigSketch()
        self.problems = QLabel("")
        self.problems.setObjectName("rig_problems")
        self.problems.setWordWrap(True)
        add = QPushButton("Add camera")
        add.clicked.connect(self.add_camera)
        remove = QPushButton("Remove camera")
        remove.clicked.connect(self._remove_camera)
        calibration = QPushButton("Calibration file...")
        calibration.setToolTip("The calibration (Georig JSON) of the selected camera")
        calibration.clicked.connect(self._choose_calibration)
        row = QHBoxLayout()
        for button in (add, remove, calibration):
            row.addWidget(button)
        row.addStretch(1)
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save | QDialogButtonBox.StandardButton.Cancel)
        self.buttons.accepted.connect(self.save)
        self.buttons.rejected.connect(self.reject)
        note = QLabel("Lever arm: camera centre minus antenna phase centre in the vehicle frame (x forward, y left, "
                      "z up). Boresight: yaw turns the optical axis right, pitch up, roll clockwise seen from "
                      "behind. Clock offset: added to the camera's frame times.")
        note.setWordWrap(True)
        note.setStyleSheet("color: #555;")
        layout = QVBoxLayout(self)
        layout.addWidget(self.table, 2)
        layout.addLayout(row)
        layout.addWidget(note)
        layout.addWidget(self.sketch, 3)
        layout.addWidget(self.problems)
        layout.addWidget(self.buttons)
        self.resize(1000, 620)
        self._fill()

    # --- table <-> rig ------------------------------------------------------------------------------------
    def _fill(self) -> None:
        self.table.blockSignals(True)
        self.table.setRowCount(len(self.rig.cameras))
        for row, cam in enumerate(self.rig.cameras):
            self.table.setItem(row, NAME_COLUMN, QTableWidgetItem(cam.name))
            item = QTableWidgetItem(cam.calibration.name if cam.calibration else "(none)")
            item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
            item.setToolTip(str(cam.calibration or "choose it with Calibration file..."))
            self.table.setItem(row, CALIBRATION_COLUMN, item)
            for offset, (_, getter, _) in enumerate(NUMBER_COLUMNS):
                cell = QTableWidgetItem(f"{getter(cam):.4g}" if offset < 6 else f"{getter(cam):.1f}")
                cell.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                self.table.setItem(row, FIRST_NUMBER_COLUMN + offset, cell)
        self.table.blockSignals(False)
        self._bad_cells.clear()
        self._check()

    def _on_item_changed(self, item: QTableWidgetItem) -> None:
        self.edited = True
        row, column = item.row(), item.column()
        cam = self.rig.cameras[row]
        if column == NAME_COLUMN:
            cam.name = item.text().strip()
        elif column >= FIRST_NUMBER_COLUMN:
            setter = NUMBER_COLUMNS[column - FIRST_NUMBER_COLUMN][2]
            try:
                value = float(item.text().replace(",", "."))
                if not np.isfinite(value):
                    raise ValueError
            except ValueError:
                self._bad_cells.add((row, column))
            else:
                self._bad_cells.discard((row, column))
                setter(cam, value)
        self.table.blockSignals(True)
        item.setBackground(BAD_CELL if (row, column) in self._bad_cells else QColor(0, 0, 0, 0))
        self.table.blockSignals(False)
        self._check()

    def set_value(self, row: int, column_header: str, text: str) -> None:
        """Type `text` into a cell (what a user's edit does), e.g. `set_value(0, "lever x fwd (m)", "1.88")`."""
        headers = ["camera", "calibration"] + [c[0] for c in NUMBER_COLUMNS]
        self.table.item(row, headers.index(column_header)).setText(text)

    def problem_list(self) -> list[str]:
        problems = [f"camera {self.rig.cameras[r].name!r}: {NUMBER_COLUMNS[c - FIRST_NUMBER_COLUMN][0]} is not a "
                    "number" for r, c in sorted(self._bad_cells)]
        return problems + rig_problems(self.rig, need_calibration=False)

    def _check(self) -> None:
        problems = self.problem_list()
        uncalibrated = [f"camera {c.name!r} has no calibration yet: calibrate it in the Calibration step (or "
                        "choose its file here) before exporting" for c in self.rig.cameras if c.calibration is None]
        if problems:
            text = "<span style='color:#b00'>" + html.escape("\n".join(problems)).replace("\n", "<br>") + "</span>"
        elif uncalibrated:
            text = "<span style='color:#b36b00'>" + html.escape("\n".join(uncalibrated)).replace("\n", "<br>") + "</span>"
        else:
            text = "<span style='color:#0a8a0a'>The rig is complete.</span>"
        self.problems.setText(text)
        self.buttons.button(QDialogButtonBox.StandardButton.Save).setEnabled(not problems)
        self.sketch.set_cameras([(c.name, tuple(float(v) for v in c.lever_arm_m), c.boresight_deg["yaw"],
                                  c.boresight_deg["pitch"]) for c in self.rig.cameras])

    # --- buttons ------------------------------------------------------------------------------------------
    def add_camera(self, name: str = "") -> None:
        taken = set(self.rig.names)
        name = name or next(f"camera{i}" for i in range(1, 100) if f"camera{i}" not in taken)
        self.rig.cameras.append(RigCamera(name=name))
        self.edited = True
        self._fill()

    def _remove_camera(self) -> None:
        row = self.table.currentRow()
        if 0 <= row < len(self.rig.cameras):
            del self.rig.cameras[row]
            self.edited = True
            self._fill()

    def _choose_calibration(self) -> None:
        row = max(self.table.currentRow(), 0)
        if not self.rig.cameras:
            return
        path, _ = QFileDialog.getOpenFileName(self, f"Calibration of {self.rig.cameras[row].name}", "",
                                              "Georig calibration (*.json);;All (*)")
        if path:
            self.set_calibration(row, Path(path))

    def set_calibration(self, row: int, path: Path) -> None:
        self.rig.cameras[row].calibration = Path(path).resolve()
        self.edited = True
        self._fill()

    def save(self) -> None:
        if self.problem_list():
            return
        path = self.rig.path or self.default_path
        if path is None:
            chosen, _ = QFileDialog.getSaveFileName(self, "Save the rig", "rig.json", "Rig (*.json)")
            if not chosen:
                return
            path = Path(chosen)
        try:
            self.saved_path = self.rig.save(path)
        except (OSError, GeorigInputError) as exc:
            self.problems.setText(f"<span style='color:#b00'>cannot save {path}: {exc}</span>")
            return
        self.rig.path = self.saved_path
        self.accept()

    def reject(self) -> None:
        """Cancel, Esc and the close button: values typed into the table are not dropped without asking."""
        if self.edited and not self.ask_discard():
            return
        super().reject()

    def ask_discard(self) -> bool:
        """Discard / Keep editing; True to discard. The question is `self.discard_dialog`."""
        box = QMessageBox(QMessageBox.Icon.Warning, "Unsaved rig changes",
                          "The rig has changes that are not saved. Discard them?",
                          QMessageBox.StandardButton.Discard | QMessageBox.StandardButton.Cancel, self)
        box.button(QMessageBox.StandardButton.Cancel).setText("Keep editing")
        box.setDefaultButton(QMessageBox.StandardButton.Cancel)
        box.setEscapeButton(QMessageBox.StandardButton.Cancel)
        self.discard_dialog = box
        return box.exec() == QMessageBox.StandardButton.Discard


class QtRigSolveReview(QDialog):
    """What the rig solve found beside the rig in use; Accept makes the solved rig the project's, Keep does not."""

    def __init__(self, current: Rig, solved: Rig, solution, summary_text: str, parent=None):
        """`solution`: the rig solve's `core.pose.rig_solve.RigSolution` (per camera its 1-sigma)."""
        super().__init__(parent)
        self.setObjectName("georig_rig_review")
        self.setWindowTitle("Rig solve: accept the solved values or keep the current ones?")
        rows = []
        for cam in solved.cameras:
            try:
                old = current.camera(cam.name)
            except GeorigInputError:
                continue
            camera_solution = solution.cameras.get(cam.name) if solution is not None else None
            std = camera_solution.std if camera_solution is not None else {}
            for header, getter, _ in NUMBER_COLUMNS:
                key = {"lever x fwd (m)": "lever_x_m", "lever y left (m)": "lever_y_m",
                       "lever z up (m)": "lever_z_m", "yaw (deg)": "yaw_deg", "pitch (deg)": "pitch_deg",
                       "roll (deg)": "roll_deg", "clock offset (ms)": "time_offset_s"}.get(header)
                sigma = std.get(key) if key else None
                if sigma is not None and key == "time_offset_s":
                    sigma = 1000.0 * sigma
                rows.append((cam.name, header, getter(old), getter(cam), sigma))
        self.table = QTableWidget(len(rows), 5)
        self.table.setObjectName("rig_review_table")
        self.table.setHorizontalHeaderLabels(["camera", "value", "in use", "solved", "1-sigma"])
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        for i, (name, header, old, new, sigma) in enumerate(rows):
            for j, text in enumerate((name, header, f"{old:.4f}", f"{new:.4f}",
                                      "" if sigma is None else f"{sigma:.4f}")):
                self.table.setItem(i, j, QTableWidgetItem(text))
        summary = QLabel(summary_text)
        summary.setObjectName("rig_review_summary")
        summary.setWordWrap(True)
        self.buttons = QDialogButtonBox()
        self.accept_button = self.buttons.addButton("Accept the solved rig", QDialogButtonBox.ButtonRole.AcceptRole)
        self.keep_button = self.buttons.addButton("Keep the current rig", QDialogButtonBox.ButtonRole.RejectRole)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.table, 1)
        layout.addWidget(summary)
        layout.addWidget(self.buttons)
        self.resize(760, 520)
