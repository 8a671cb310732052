"""Cancelling the demo build stops its rendering within a few frames (it ran on to the end of the clip being
rendered: 2-10 s after Cancel in the app), and leaves no stamp that would make a half-built demo look complete."""
from __future__ import annotations

import pytest

from core.demo import QUICK, build_demo_dataset
from core.progress import CancelToken, Progress
from core.synthetic.checkerboard import CheckerboardRenderer


def test_cancel_stops_the_board_video_between_frames(tmp_path, monkeypatch):
    from core.errors import Cancelled

    token = CancelToken()
    rendered = []
    render = CheckerboardRenderer.render

    def counting(self, *args, **kwargs):
        rendered.append(1)
        if len(rendered) == 3:
            token.cancel()
        return render(self, *args, **kwargs)

    monkeypatch.setattr(CheckerboardRenderer, "render", counting)
    with pytest.raises(Cancelled):
        build_demo_dataset(tmp_path / "demo", Progress(token=token), QUICK)
    assert len(rendered) <= 3 + 5          # the frames already queued ahead of the encoder, no more
    assert not (tmp_path / "demo" / "demo.json").exists()
