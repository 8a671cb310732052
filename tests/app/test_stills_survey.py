"""A folder of JPEG stills added in the Survey step is a clip of the export: timed on the survey page, exported by
the wizard as the input's image data with the export's tags, posed as the video's frames at the same times."""
from __future__ import annotations

import csv
import datetime as dt
import io

import numpy as np
import piexif

from app_waits import wait_for_jobs


def _rows(frames_csv) -> list[dict]:
    with open(frames_csv, newline="") as handle:
        return list(csv.DictReader(handle))


def _stills_from_the_demo_drive(small_demo, folder, count=4):
    """Frames of the demo drive (PyAV) as JPEGs, each with the UTC of a row of the demo's own export as its EXIF
    time (+00:00): the rows they should reproduce."""
    import av
    import cv2

    rows = _rows(small_demo.frames_csv)[2:2 + 3 * count:3]
    wanted = {int(r["frame_index"]): r for r in rows}
    folder.mkdir()
    with av.open(str(small_demo.drive_video)) as container:
        for index, frame in enumerate(container.decode(video=0)):
            if index not in wanted:
                continue
            when = dt.datetime.strptime(wanted[index]["utc"], "%Y-%m-%dT%H:%M:%S.%fZ")
            exif = piexif.dump({"Exif": {piexif.ExifIFD.DateTimeOriginal: when.strftime("%Y:%m:%d %H:%M:%S").encode(),
                                         piexif.ExifIFD.SubSecTimeOriginal: f"{when.microsecond // 1000:03d}".encode(),
                                         piexif.ExifIFD.OffsetTimeOriginal: b"+00:00"}})
            out = io.BytesIO()
            piexif.insert(exif, cv2.imencode(".jpg", frame.to_ndarray(format="bgr24"))[1].tobytes(), out)
            (folder / f"G{index:07d}.JPG").write_bytes(out.getvalue())
    return rows


def test_a_folder_of_stills_from_the_survey_step_is_exported(window, qtbot, small_demo, tmp_path):
    from core.export.tags import strip_app_segments

    folder = tmp_path / "front"
    rows = _stills_from_the_demo_drive(small_demo, folder)
    survey = window.panel("survey")
    window.show_panel("survey")
    survey.add_paths([folder])
    wait_for_jobs(qtbot, window)
    project = window.context.project
    assert folder in project.export.videos and small_demo.drive_video in project.export.videos
    row = next(r for r in survey.overview.rows if r.clip.path == folder)
    assert row.frames == len(rows) and row.covered and not row.problem

    project.export.videos = [folder]   # the stills alone
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    visited = []
    while wizard.currentPage() is not wizard.run_page:   # Next, page by page, to the run (which starts it)
        assert wizard.currentId() not in visited, f"the wizard stays on {wizard.currentPage().title()!r}"
        visited.append(wizard.currentId())
        wizard.next()
        wait_for_jobs(qtbot, window)
    wait_for_jobs(qtbot, window)
    assert wizard.run_page.state == "done"
    out = project.export.output_dir
    exported = _rows(out / "frames.csv")
    assert [r["image"] for r in exported] == [f"front_G{int(r['frame_index']):07d}.jpg" for r in rows]
    assert {r["video"] for r in exported} == {"front"}
    for still, video_row in zip(exported, rows):
        source = (folder / f"G{int(video_row['frame_index']):07d}.JPG").read_bytes()
        assert strip_app_segments((out / still["image"]).read_bytes())[2:] == strip_app_segments(source)[2:]
        centre = [float(still[c]) - float(video_row[c]) for c in ("easting", "northing", "height_m")]
        assert np.abs(centre).max() < 0.01   # the same pose as the video's frame (times to the millisecond)


def test_stills_without_times_are_timed_by_a_manual_start_and_interval_in_the_wizard(window, qtbot, small_demo,
                                                                                       tmp_path):
    """The CLI's --start with --interval had no field in the app: stills without EXIF times could not be
    exported from the wizard ("needs --interval")."""
    from core.export.tags import strip_app_segments
    from core.timing.utc import iso_utc_ms, parse_iso_utc

    folder = tmp_path / "front"
    rows = _stills_from_the_demo_drive(small_demo, folder)
    for still in folder.iterdir():                       # the EXIF removed: only names and a manual clock
        still.write_bytes(strip_app_segments(still.read_bytes()))
    times = [parse_iso_utc(r["utc"]) for r in rows]
    interval = round(float(np.mean(np.diff(times))), 3)   # the box keeps milliseconds
    project = window.context.project
    project.export.videos = [folder]
    project.export.time_source = "manual"
    project.export.start = iso_utc_ms(times[0])
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    wizard.next()
    wait_for_jobs(qtbot, window)
    page = wizard.time_page
    assert "--interval" in page.check.text() or "interval" in page.check.text()
    page.interval.setValue(interval)
    page.interval.editingFinished.emit()
    wait_for_jobs(qtbot, window)
    assert project.export.still_interval_s == interval and "interval" not in page.check.text().lower()
    while wizard.currentPage() is not wizard.run_page:
        wizard.next()
        wait_for_jobs(qtbot, window)
    wait_for_jobs(qtbot, window)
    assert wizard.run_page.state == "done"
    exported = _rows(project.export.output_dir / "frames.csv")
    assert len(exported) == len(rows)
    for k, (still, video_row) in enumerate(zip(exported, rows)):
        manual = times[0] + k * interval
        assert abs(parse_iso_utc(still["utc"]) - manual) < 1.5e-3
        moved = 12.0 * abs(manual - times[k]) + 0.01     # metres: the demo drives at 11.2 m/s
        centre = [float(still[c]) - float(video_row[c]) for c in ("easting", "northing", "height_m")]
        assert np.abs(centre).max() < moved
