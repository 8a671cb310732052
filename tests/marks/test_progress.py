"""Propagation reports its progress and stops when cancelled, in both modes (as every long core operation)."""
from __future__ import annotations

import sys

import cv2
import pytest

from core.errors import Cancelled
from core.marks.propagate import propagate_marks
from core.progress import Progress


@pytest.mark.parametrize("with_coordinates", [True, False])
def test_progress_and_cancel(exported, with_coordinates):
    updates = []
    progress = Progress(on_update=lambda done, total, label: updates.append((done, total)))
    points = exported.points_world if with_coordinates else None
    videos = {exported.drive.video.name: exported.drive.video}

    def cancel_midway(done, total, label):
        updates.append((done, total))
        if total and done >= total // 3:
            progress.token.cancel()

    process_state = (sys.getswitchinterval(), cv2.getNumThreads())   # tracking changes both while it runs
    propagate_marks(exported.table, exported.camera, exported.seeds[:2], points, videos, progress=progress)
    assert (sys.getswitchinterval(), cv2.getNumThreads()) == process_state
    done, total = updates[-1]
    assert total and 0 < done <= total and len(updates) > 2

    progress = Progress(on_update=cancel_midway)
    with pytest.raises(Cancelled):
        propagate_marks(exported.table, exported.camera, exported.seeds, points, videos, progress=progress)
    assert (sys.getswitchinterval(), cv2.getNumThreads()) == process_state   # also after a cancel
