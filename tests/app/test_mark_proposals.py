"""'Find in other frames' in the control-point panel: proposals from one mark, each with its status and reason,
accepted with a key (the residuals updating), rejected with a key (nothing marked); undo takes it back."""
import math

from PySide6.QtCore import Qt

from app_waits import wait_for_jobs
from core.project import DeleteMark


def _row(panel, gcp_id):
    return next(r for r in panel._gcp_rows() if r["id"] == gcp_id)


def test_find_in_other_frames(window, qtbot):
    panel = window.panel("control_points")
    window.show_panel("control_points")
    project = window.context.project
    image = panel.current_image
    counts = {}
    for m in project.control_points.marks:
        counts[m.point_id] = counts.get(m.point_id, 0) + 1
    gcp_id = max((m.point_id for m in project.marks_in(image)), key=lambda p: counts[p])
    clicked = {m.image: m for m in project.control_points.marks if m.point_id == gcp_id and m.image != image}
    assert len(clicked) >= 2
    for other in clicked:                      # forget the clicks in the other frames
        window.context.push(DeleteMark(other, gcp_id))
    panel.select_image(image)
    panel.set_active_gcp(gcp_id)
    proposals = panel.proposals
    qtbot.mouseClick(proposals.find_button, Qt.MouseButton.LeftButton)
    wait_for_jobs(qtbot, window)
    assert proposals.point_id == gcp_id and proposals.proposals
    assert {p.status for p in proposals.proposals} <= {"accepted", "needs_review", "rejected"}
    for p in proposals.proposals:
        assert p.status == "accepted" or p.reason       # every proposal not accepted says why
        if p.status == "accepted" and p.image in clicked:  # an accepted one sits where the user had clicked
            assert math.hypot(p.u - clicked[p.image].u, p.v - clicked[p.image].v) < 1.5
    assert "prediction error" in proposals.summary.text()

    # the demo's export has the nominal rig (30-40 px prediction errors): proposals there are for review;
    # the user confirms one with A
    target = max((p for p in proposals.proposals if p.u == p.u), key=lambda p: p.score)
    proposals.list.setCurrentRow(proposals.proposals.index(target))
    assert panel.current_image == target.image       # choosing a proposal shows its frame
    qtbot.keyClick(proposals.list, Qt.Key.Key_A)
    mark = project.find_mark(target.image, gcp_id)
    assert mark is not None and abs(mark.u - target.u) < 1e-6
    panel.select_image(target.image)
    residual = _row(panel, gcp_id)["residual"]
    assert residual is not None                         # the frame's residuals now include the accepted mark

    others = [p for p in proposals.proposals if p.image != target.image]
    if others:
        proposals.list.setCurrentRow(proposals.proposals.index(others[0]))
        qtbot.keyClick(proposals.list, Qt.Key.Key_R)
        assert project.find_mark(others[0].image, gcp_id) is None
        assert "dismissed" in proposals.list.item(proposals.proposals.index(others[0])).text()
    window.undo_action.trigger()
    assert project.find_mark(target.image, gcp_id) is None
