"""A careless user's files, through what the app shows: each is one line naming the file and the problem."""
from __future__ import annotations

from app.models.survey_data import survey_overview


def test_an_empty_or_cut_off_video_says_what_it_is(small_demo, tmp_path):
    """An MP4 cut off before the camera wrote its index (power lost mid-recording) and an empty file read as
    "not a readable video ([Errno 1094995529] Invalid data found when processing input: '<path>')"."""
    truncated = tmp_path / "front cut ü.mp4"
    data = small_demo.drive_video.read_bytes()
    assert data[4:8] == b"ftyp" and data.find(b"moov") > len(data) // 2   # the index is written last
    truncated.write_bytes(data[: len(data) // 3])
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    renamed = tmp_path / "trajectory.mp4"
    renamed.write_bytes(small_demo.trajectory_pos.read_bytes())
    overview = survey_overview([truncated, empty, renamed], None, None, "mtime", "", "", "", 0.0)
    problems = {row.clip.path.name: row.problem for row in overview.rows}
    assert problems["front cut ü.mp4"].startswith("a truncated MP4: it has no index ('moov' box)")
    assert problems["empty.mp4"] == "empty file (0 bytes), not a video"
    assert problems["trajectory.mp4"] == "not a readable video (Invalid data found when processing input)"
    assert not any("Errno" in p for p in problems.values())


def test_gcps_in_a_geographic_crs_are_refused_by_the_cli_too(small_demo, tmp_path, capsys):
    """`georig pnp --crs EPSG:4326` on an easting/northing GCP file wrote poses labelled EPSG:4326 (exit 0);
    `read_gcps`, which the app's control-point panel calls too, now refuses it: one line, exit 2, no output."""
    from cli.main import main

    out = tmp_path / "poses.json"
    status = main(["pnp", "--calib", str(small_demo.calibration_json), "--gcps", str(small_demo.gcps_csv),
                   "--marks", str(small_demo.marks_csv), "--crs", "EPSG:4326", "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and not out.exists()
    assert len(err) == 1 and str(small_demo.gcps_csv) in err[0] and "is not a projected CRS" in err[0]


def test_frames_whose_folder_was_deleted_do_not_empty_the_survey(window, qtbot, tmp_path):
    """A project whose exported frames' folder was moved or deleted: the survey step's whole overview failed
    ("<folder>: no such file or folder") and showed no clip at all; now the clips are listed."""
    from app_waits import wait_for_jobs
    from core.project import SetSetting

    survey = window.panel("survey")
    videos = list(window.context.project.export.videos)
    assert videos and [r.clip.path for r in survey.overview.rows if r.clip.kind == "video"] == videos
    assert all(survey.timeline.getAxis(side).style["showValues"] for side in ("bottom", "left"))   # clip times
    gone = tmp_path / "deleted export" / "front_000012.jpg"
    window.context.push(SetSetting("control_points", "images", [gone]))
    wait_for_jobs(qtbot, window)
    assert window.context.last_error_dialog is None
    assert [r.clip.path for r in survey.overview.rows if r.clip.kind == "video"] == videos


def test_an_empty_sync_plot_shows_no_made_up_times(qtbot):
    """A new project's sync plot read "00.250 00.500 00.750" along its time axis (a quarter second after 1970)
    and 0..1 up the side; empty, it shows no numbers, and the survey's clips bring them back."""
    from app.shell.qt_main_window import QtMainWindow

    window = QtMainWindow()
    qtbot.addWidget(window)
    timeline = window.panel("survey").timeline
    assert not any(timeline.getAxis(side).style["showValues"] for side in ("bottom", "left"))
