""""Find in other frames": the selected control point's marks proposed in the other frames of its export.

From the mark of the selected GCP in the frame on screen, `app.jobs.mark_propagation_job` (core.marks) finds
the point in the export's other frames, predicted from its coordinates and refined on the image. The proposals
are listed with their status (accepted / needs review / rejected), score and reason; choosing one shows its
frame centred on it. A (or Enter) accepts the proposal: it becomes an ordinary mark through the undo stack, so
the pose, the residual table and the measured points update as after a click; R (or Delete) rejects it.
"Accept all good" accepts every proposal the propagation accepted.
"""
from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QHBoxLayout, QLabel, QListWidget, QListWidgetItem, QPushButton, QVBoxLayout, QWidget

from app.jobs.mark_propagation_job import find_in_other_frames
from core.marks.records import ACCEPTED, NEEDS_REVIEW, REJECTED

PROPAGATE_KEY = "find in other frames"
STATUS_COLOURS = {ACCEPTED: QColor(0, 150, 0), NEEDS_REVIEW: QColor(200, 130, 0), REJECTED: QColor(200, 0, 0)}
TAKEN, DISMISSED = "marked", "dismissed"   # what the user did with a proposal


class QtProposalList(QListWidget):
    """The list of proposals; A / Enter accept the current one, R / Delete reject it."""

    accept_key = Signal()
    reject_key = Signal()

    def keyPressEvent(self, event) -> None:
        if event.key() in (Qt.Key.Key_A, Qt.Key.Key_Return, Qt.Key.Key_Enter):
            self.accept_key.emit()
        elif event.key() in (Qt.Key.Key_R, Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            self.reject_key.emit()
        else:
            super().keyPressEvent(event)


class QtMarkProposals(QWidget):
    """The proposals for one point, beside the control-point panel (`panel`), which it drives."""

    def __init__(self, panel, parent=None):
        super().__init__(parent)
        self.panel = panel
        self.point_id: str | None = None
        self.proposals: list = []
        self.decisions: dict[str, str] = {}   # image -> TAKEN / DISMISSED
        self.find_button = QPushButton("Find in other frames")
        self.find_button.setObjectName("cp_find_others")
        self.find_button.setToolTip("Propose the selected GCP's marks in the other frames of the export, from its "
                                    "mark in this frame (prediction from the poses, template match, X-corner fit)")
        self.find_button.clicked.connect(self.find)
        self.accept_all_button = QPushButton("Accept all good")
        self.accept_all_button.setObjectName("cp_accept_all")
        self.accept_all_button.setToolTip("Mark every proposal the propagation accepted")
        self.accept_all_button.clicked.connect(self.accept_all)
        self.accept_all_button.setEnabled(False)
        self.summary = QLabel("Select a GCP marked in this frame, then find it in the other frames. "
                              "A: accept, R: reject.")
        self.summary.setObjectName("cp_proposals_summary")
        self.summary.setWordWrap(True)
        self.list = QtProposalList()
        self.list.setObjectName("cp_proposals")
        self.list.currentRowChanged.connect(self._show_current)
        self.list.accept_key.connect(self.accept_current)
        self.list.reject_key.connect(self.reject_current)
        row = QHBoxLayout()
        row.addWidget(self.find_button)
        row.addWidget(self.accept_all_button)
        row.addStretch(1)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addLayout(row)
        layout.addWidget(self.summary)
        layout.addWidget(self.list, 1)

    # --- running ---------------------------------------------------------------------------------------------
    def find(self) -> None:
        panel = self.panel
        point_id, image = panel.active_gcp, panel.current_image
        seed = panel.project.find_mark(image, point_id) if point_id and image else None
        if seed is None:
            self.summary.setText("Mark the selected GCP in this frame first: its mark is the seed.")
            return
        cp = panel.project.control_points
        self.point_id = point_id
        self.summary.setText(f"Finding <b>{point_id}</b> in the other frames...")
        panel.context.jobs.start(f"Finding {point_id} in the other frames", find_in_other_frames, list(cp.images),
                                 cp.calibration, cp.gcps, cp.crs, cp.gcp_datum, point_id, image, (seed.u, seed.v),
                                 key=PROPAGATE_KEY, on_done=lambda found: self.show_proposals(point_id, *found))

    def show_proposals(self, point_id: str, proposals, summary: str) -> None:
        self.point_id, self.proposals, self.decisions = point_id, list(proposals), {}
        self.summary.setText(f"<b>{point_id}</b>: {summary}")
        self.accept_all_button.setEnabled(any(p.status == ACCEPTED for p in self.proposals))
        self._fill()
        if self.proposals:
            self.list.setCurrentRow(0)
            self.list.setFocus()

    def _fill(self) -> None:
        current = self.list.currentRow()
        self.list.blockSignals(True)
        self.list.clear()
        for proposal in self.proposals:
            decided = self.decisions.get(proposal.image, "")
            text = f"{proposal.image}  {proposal.status}  NCC {proposal.score:.2f}"
            if proposal.reason:
                text += f"  {proposal.reason}"
            if decided:
                text = f"[{decided}] {text}"
            item = QListWidgetItem(text)
            item.setForeground(STATUS_COLOURS.get(proposal.status, QColor(0, 0, 0)))
            self.list.addItem(item)
        self.list.blockSignals(False)
        if 0 <= current < self.list.count():
            self.list.setCurrentRow(current)

    def _show_current(self, row: int) -> None:
        if 0 <= row < len(self.proposals):
            proposal = self.proposals[row]
            self.panel.select_image(proposal.image)
            if proposal.u == proposal.u:  # not NaN
                self.panel.view.zoom_to(proposal.u, proposal.v, max(self.panel.view.zoom_factor(), 2.0))

    # --- deciding --------------------------------------------------------------------------------------------
    def accept_current(self) -> None:
        row = self.list.currentRow()
        if 0 <= row < len(self.proposals):
            self._take(self.proposals[row])
            self._advance(row)

    def reject_current(self) -> None:
        row = self.list.currentRow()
        if 0 <= row < len(self.proposals):
            self.decisions[self.proposals[row].image] = DISMISSED
            self._fill()
            self._advance(row)

    def accept_all(self) -> None:
        for proposal in self.proposals:
            if proposal.status == ACCEPTED and proposal.image not in self.decisions:
                self._take(proposal)
        self._fill()

    def _take(self, proposal) -> None:
        from core.project import Mark, SetMark

        if proposal.u != proposal.u:  # NaN: nothing was found there
            return
        self.panel.context.push(SetMark(Mark(proposal.image, self.point_id, float(proposal.u), float(proposal.v))))
        self.decisions[proposal.image] = TAKEN
        self._fill()

    def _advance(self, row: int) -> None:
        if row + 1 < self.list.count():
            self.list.setCurrentRow(row + 1)
