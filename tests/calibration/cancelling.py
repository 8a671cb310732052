"""A progress reporter whose user cancels after a given number of frames (the calibration cancel tests)."""
from __future__ import annotations

from core.progress import Progress


def progress_cancelled_after(frames: int) -> tuple[Progress, list[int]]:
    """(progress, seen): `progress` cancels its token once `frames` frames are done (a video's parts report
    several at a time); `seen` collects the done counts it was told."""
    progress = Progress()
    seen: list[int] = []

    def on_update(done, total, label):
        seen.append(done)
        if done >= frames:
            progress.token.cancel()

    progress.on_update = on_update
    return progress, seen
