"""Esc in the rig editor dropped the lever arms and boresights typed into its table without a word: it now
asks, and keeping on editing keeps every value."""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt

from app.panels.qt_rig_editor import QtRigEditor, new_rig


def test_esc_asks_before_dropping_typed_values(qtbot, tmp_path):
    editor = QtRigEditor(new_rig(["front"]), tmp_path / "rig.json")
    qtbot.addWidget(editor)
    editor.show()
    answers = []
    editor.ask_discard = lambda: answers.append("asked") or answers[-1] == "discard"
    qtbot.keyClick(editor, Qt.Key.Key_Escape)           # nothing typed yet: closes without a question
    assert answers == [] and not editor.isVisible()

    editor = QtRigEditor(new_rig(["front"]), tmp_path / "rig.json")
    qtbot.addWidget(editor)
    editor.show()
    replies = iter([False, True])
    editor.ask_discard = lambda: next(replies)
    editor.set_value(0, "lever x fwd (m)", "1.88")
    qtbot.keyClick(editor, Qt.Key.Key_Escape)           # "Keep editing"
    assert editor.isVisible() and np.isclose(editor.rig.cameras[0].lever_arm_m[0], 1.88)
    assert editor.table.item(0, 2).text() == "1.88"
    editor.close()                                      # the close button asks too: "Discard"
    assert not editor.isVisible() and not (tmp_path / "rig.json").exists()


def test_the_question_defaults_to_keep_editing(qtbot, tmp_path):
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QMessageBox

    editor = QtRigEditor(new_rig(["front"]), tmp_path / "rig.json")
    qtbot.addWidget(editor)
    editor.show()
    editor.set_value(0, "yaw (deg)", "2.5")
    QTimer.singleShot(0, lambda: qtbot.keyClick(editor.discard_dialog, Qt.Key.Key_Return))
    editor.reject()
    assert editor.discard_dialog.defaultButton() is editor.discard_dialog.button(QMessageBox.StandardButton.Cancel)
    assert editor.isVisible() and editor.rig.cameras[0].boresight_deg["yaw"] == 2.5
