"""The trajectory panel: plan view by quality with the frames, heading/speed, the video span, gaps, hover."""
import numpy as np
from PySide6.QtCore import QPointF

from app_waits import wait_for_jobs
from core.project import SetSetting


def test_trajectory_plots_the_track_the_video_span_and_hover(window, qtbot):
    panel = window.panel("trajectory")
    window.show_panel("trajectory")
    qtbot.waitUntil(lambda: panel.plan.plotItem.vb.width() > 100)  # laid out once shown
    panel.plan.plotItem.vb.autoRange()  # what the first paint does
    data = panel.data
    assert data is not None and len(data.trajectory) > 20
    assert len(data.videos) == 1 and data.trajectory.t_utc[0] <= data.videos[0].start_utc
    assert data.frame_easting.size > 0
    assert np.nanmax(data.speed_mps) > 10.0  # the demo drives at 11.2 m/s
    assert "inside the GNSS span" in panel.header.text()
    # hover over the middle of the track shows that epoch's time, quality and sigmas
    mid = len(data.trajectory) // 2
    e0, n0 = panel.origin
    scene = panel.plan.plotItem.vb.mapViewToScene(QPointF(data.easting[mid] - e0, data.northing[mid] - n0))
    panel._make_hover(panel.plan)((scene,))
    text = panel.hover.text()
    assert "UTC" in text and "Q=fix" in text and "sigma_h=" in text


def test_a_gap_in_the_trajectory_is_highlighted(window, qtbot, small_demo, tmp_path):
    from core.trajectory.reader import read_trajectory
    from core.trajectory.writers import write_rtklib_pos

    trajectory = read_trajectory(small_demo.trajectory_pos)
    t = trajectory.t_utc
    keep = (t < t[0] + 4.0) | (t > t[0] + 6.5)  # a 2.5 s outage
    gapped = write_rtklib_pos(tmp_path / "gap.pos", trajectory.select(keep), time_scale="GPST")
    window.context.push(SetSetting("trajectory", "path", gapped))
    wait_for_jobs(qtbot, window)
    data = window.panel("trajectory").data
    assert len(data.gaps) == 1
    start, end = data.gaps[0]
    assert abs((end - start) - 2.7) < 0.25
    assert "1 gap(s)" in window.panel("trajectory").header.text()


def test_binary_garbage_as_trajectory_is_a_dialog(window, qtbot, tmp_path):
    panel = window.panel("trajectory")
    garbage = tmp_path / "drive.pos"
    garbage.write_bytes(bytes(range(256)) * 8)
    window.context.push(SetSetting("trajectory", "path", garbage))
    wait_for_jobs(qtbot, window)
    text = window.context.last_error_dialog.text()
    assert str(garbage) in text and "binary data" in text
    assert panel.data is None and "not shown" in panel.header.text()
    window.undo_action.trigger()
    wait_for_jobs(qtbot, window)
    assert panel.data is not None


def test_a_slow_nearly_static_gpx_has_no_gaps_and_says_why_there_is_no_heading(window, qtbot, tmp_path):
    """A 0.2 Hz logger left on a tripod: 37 epochs 5 s apart, centimetres of jitter. Its regular epochs are not
    gaps; the heading plot says why it is empty; the GPX height warning shows its <ele>."""
    rng = np.random.default_rng(3)
    points = []
    for i in range(37):
        lat = 40.0 + rng.normal(0.0, 1e-7)   # about 1 cm
        lon = -83.0 + rng.normal(0.0, 1e-7)
        points.append(f'<trkpt lat="{lat:.9f}" lon="{lon:.9f}"><ele>200.0</ele>'
                      f"<time>2024-06-12T15:{30 + (5 * i) // 60:02d}:{(5 * i) % 60:02d}Z</time></trkpt>")
    gpx = tmp_path / "tripod.gpx"
    gpx.write_text('<?xml version="1.0"?><gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">'
                   f"<trk><trkseg>{''.join(points)}</trkseg></trk></gpx>")
    window.context.push(SetSetting("trajectory", "path", gpx))
    wait_for_jobs(qtbot, window)
    panel = window.panel("trajectory")
    assert len(panel.data.trajectory) == 37 and panel.data.gaps == []
    assert "0 gap(s) over 7.5 s" in panel.header.text()
    assert "never moves faster than 0.5 m/s" in panel.heading.plotItem.titleLabel.text
    from PySide6.QtGui import QTextDocument

    document = QTextDocument()
    document.setHtml(panel.header.text())
    assert "heights taken as given (<ele>)" in document.toPlainText()
