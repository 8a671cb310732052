"""The export wizard driven through its buttons: the JPEGs land in the folder with their geotags; Cancel stops a
running export as "cancelled" (not an error) and leaves only whole files."""
import threading

import cv2
import piexif
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLabel, QWizard

from app.jobs import export_job
from app_waits import wait_for_jobs


def _click_next_until(qtbot, wizard, page):
    for _ in range(10):
        if wizard.currentPage() is page:
            return
        qtbot.mouseClick(wizard.button(QWizard.WizardButton.NextButton), Qt.MouseButton.LeftButton)
    raise AssertionError(f"the wizard stopped at {wizard.currentPage().title()!r}")


def test_export_through_the_wizard_writes_tagged_jpegs(window, qtbot):
    window.show_panel("export")
    panel = window.panel("export")
    wizard = panel.wizard
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.time_page)
    wait_for_jobs(qtbot, window)   # the clip spans are checked by a job
    assert "inside the GNSS span" in wizard.time_page.check.text()
    _click_next_until(qtbot, wizard, wizard.run_page)
    wait_for_jobs(qtbot, window)
    assert wizard.run_page.state == "done"
    _click_next_until(qtbot, wizard, wizard.summary_page)
    result = wizard.run_page.outcome
    # Finish and Esc never take the wizard away: it starts again at its first page
    qtbot.keyClick(wizard, Qt.Key.Key_Escape)
    assert wizard.isVisible() and wizard.currentPage() is wizard.summary_page
    qtbot.mouseClick(wizard.button(QWizard.WizardButton.FinishButton), Qt.MouseButton.LeftButton)
    assert wizard.isVisible() and wizard.currentPage() is wizard.videos_page
    out = window.context.project.export.output_dir
    jpegs = sorted(out.glob("*.jpg"))
    assert len(jpegs) == result.frames_written >= 8  # 6 s at 2 frames/s, less frames outside the trajectory
    assert f"{result.frames_written} frames written" in wizard.summary_page.text.toPlainText()
    assert (out / "frames.csv").exists() and (out / "geo.txt").exists()
    # The summary links the export's import guide.
    assert "Import guide: IMPORT.md" in wizard.summary_page.text.toPlainText() and (out / "IMPORT.md").is_file()
    assert (out / "IMPORT.md").resolve().as_uri() in wizard.summary_page.text.toHtml()
    exif = piexif.load(str(jpegs[0]))
    assert piexif.GPSIFD.GPSLatitude in exif["GPS"] and b"<x:xmpmeta" in jpegs[0].read_bytes()
    assert "exported" in panel.caption.toPlainText() and panel.frames_model.rowCount() == result.frames_written
    assert panel.preview.image_size() == (640, 480)


def test_cancel_stops_a_running_export(window, qtbot, monkeypatch):
    """Cancel in the middle of writing JPEGs: the export is held after its third frame until Cancel is clicked,
    so the click always lands mid-export; the core then raises Cancelled at its next frame."""

    gate = threading.Event()
    real_run_export = export_job.run_export

    def held_run_export(request, progress):
        advance = progress.advance

        def advance_then_hold(n=1):
            advance(n)
            if progress.label == "exporting" and progress.done == 3:
                assert gate.wait(30), "the test never clicked Cancel"

        progress.advance = advance_then_hold
        return real_run_export(request, progress=progress)

    monkeypatch.setattr(export_job, "run_export", held_run_export)
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    window.context.project.export.fps = 12.0  # every frame: 72 to write
    _click_next_until(qtbot, wizard, wizard.run_page)
    qtbot.waitUntil(lambda: wizard.run_page.bar.value() >= 3, timeout=30000)
    assert wizard.run_page.state == "running"
    qtbot.mouseClick(wizard.run_page.cancel, Qt.MouseButton.LeftButton)
    gate.set()
    wait_for_jobs(qtbot, window)
    qtbot.waitUntil(lambda: wizard.run_page.state != "running", timeout=30000)
    assert wizard.run_page.state == "cancelled"
    assert "cancelled" in wizard.run_page.label.text()
    assert window.context.last_error_dialog is None, "a cancel is not an error"
    assert not wizard.button(QWizard.WizardButton.NextButton).isEnabled()
    out = window.context.project.export.output_dir
    jpegs = list(out.glob("*.jpg"))
    assert len(jpegs) < 72, "stopped mid-export (frames in flight at the click may or may not be on disk)"
    assert not list(out.glob("*.part")) and not list(out.glob(".*.part"))
    for jpeg in jpegs:
        assert cv2.imread(str(jpeg)) is not None, f"{jpeg.name} is whole"


def test_export_into_a_full_folder_is_refused_before_running(window, qtbot, tmp_path):
    window.show_panel("export")
    wizard = window.panel("export").wizard
    project = window.context.project
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("the user's file")
    project.export.output_dir, project.export.overwrite = full, False
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.output_page)
    qtbot.mouseClick(wizard.button(QWizard.WizardButton.NextButton), Qt.MouseButton.LeftButton)
    assert wizard.currentPage() is wizard.output_page
    assert "not empty" in window.context.last_error_dialog.text()
    assert sorted(p.name for p in full.iterdir()) == ["keep.txt"]


@pytest.mark.parametrize("case", ["input folder", "unknown crs", "geographic crs", "relative folder", "bad start",
                                  "naive end"])
def test_the_wizard_refuses_before_ready_what_the_export_would_refuse(window, qtbot, case):
    """The review said "Ready." for an output folder holding the survey's video (with "write into a folder that
    already holds files" ticked), for CRS EPSG:999999 and for a start time "yesterday"; the export then failed
    after Start (naming the CLI's --start). Now the output page names the problem and nothing is written."""
    window.show_panel("export")
    wizard = window.panel("export").wizard
    project = window.context.project
    video_folder = project.export.videos[0].parent
    before = sorted(p.name for p in video_folder.iterdir())
    project.export.overwrite = True
    if case == "input folder":
        project.export.output_dir, expected = video_folder, "holds an input"
    elif case == "bad start":
        project.export.start, expected = "yesterday", "the start 'yesterday' is not an ISO 8601 date and time"
    elif case == "naive end":
        project.export.end, expected = "2024-06-12T15:30:05", "has no time zone: add one (Z, +02:00) or set the"
    elif case == "relative folder":
        project.export.output_dir, expected = type(video_folder)("survey/export"), "full path"
    else:
        project.export.crs = "EPSG:999999" if case == "unknown crs" else "EPSG:4326"
        expected = "unknown CRS 'EPSG:999999'" if case == "unknown crs" else "not a projected CRS"
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.output_page)
    qtbot.mouseClick(wizard.button(QWizard.WizardButton.NextButton), Qt.MouseButton.LeftButton)
    assert wizard.currentPage() is wizard.output_page
    assert expected in window.context.last_error_dialog.text()
    assert "Not ready" in export_job.review_html(project)
    assert sorted(p.name for p in video_folder.iterdir()) == before


def test_a_failed_export_does_not_show_a_full_progress_bar(window, qtbot, monkeypatch):
    from core.errors import GeorigInputError

    def failing_export(request, progress=None):
        progress.start(4, "reading the trajectory")
        for _ in range(4):
            progress.advance()
        raise GeorigInputError("the disk went away", request.setup.output_dir)

    monkeypatch.setattr(export_job, "run_export", failing_export)
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.run_page)
    wait_for_jobs(qtbot, window)
    page = wizard.run_page
    assert page.state == "failed" and "the disk went away" in page.log.toPlainText()
    assert page.bar.value() < page.bar.maximum()


def test_no_back_while_the_export_runs(window, qtbot, monkeypatch):
    """Back during a running export, then Start again, began a second export into the same staging folder while
    the first was still stopping. Back is off until the export has ended (here: cancelled), then on again."""
    from core.errors import Cancelled

    gate = threading.Event()

    def held_export(request, progress=None):
        progress.start(10, "exporting")
        progress.advance()
        gate.wait(30)
        progress.check()
        raise Cancelled()

    monkeypatch.setattr(export_job, "run_export", held_export)
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.run_page)
    back = wizard.button(QWizard.WizardButton.BackButton)
    assert wizard.run_page.state == "running" and not back.isEnabled()
    qtbot.mouseClick(back, Qt.MouseButton.LeftButton)
    assert wizard.currentPage() is wizard.run_page
    qtbot.mouseClick(wizard.run_page.cancel, Qt.MouseButton.LeftButton)
    gate.set()
    wait_for_jobs(qtbot, window)
    qtbot.waitUntil(lambda: wizard.run_page.state == "cancelled", timeout=10000)
    assert back.isEnabled()
    qtbot.mouseClick(back, Qt.MouseButton.LeftButton)
    assert wizard.currentPage() is wizard.review_page
    assert wizard.button(QWizard.WizardButton.NextButton).text() == "Start the export"


def test_an_export_window_that_holds_no_frame_is_one_line_not_a_proj_error(window, qtbot, tmp_path, capsys):
    """An end time before the drive: the export failed with "Unexpected error (ProjError): longitude and latitude
    must be same size" in the app and a traceback (exit 1) from `georig export --end`; PROJ refused the empty
    array of frames. Now both say that no frame is in the window, with the clip's and trajectory's spans."""
    from cli.main import main

    project = window.context.project
    project.export.end = "2000-01-01T00:00:00Z"
    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.run_page)
    wait_for_jobs(qtbot, window)
    text = window.context.last_error_dialog.text()
    assert wizard.run_page.state == "failed" and "no frame in the requested window" in text
    assert "Unexpected" not in text and "ProjError" not in text

    out = tmp_path / "cli export"
    status = main(["export", *map(str, project.export.videos), "--trajectory", str(project.trajectory.path),
                   "--rig", str(project.rig), "--end", "2000-01-01T00:00:00Z", "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "no frame in the requested window" in err[0] and not out.exists()



@pytest.mark.slow
def test_the_wizard_runs_the_same_export_on_a_dask_scheduler(window, qtbot):
    """The output page's scheduler field ('local': Dask worker processes on this computer) runs the same export
    on the cluster: the JPEGs and frames.csv are the bytes of the in-process export of the same settings."""
    pytest.importorskip("distributed")
    from dataclasses import replace


    window.show_panel("export")
    wizard = window.panel("export").wizard
    wizard.restart()
    _click_next_until(qtbot, wizard, wizard.output_page)
    field = wizard.output_page.scheduler
    field.setText("local")
    field.editingFinished.emit()
    assert window.context.project.export.scheduler == "local"
    _click_next_until(qtbot, wizard, wizard.run_page)
    assert "the Dask scheduler local" in export_job.review_html(window.context.project)
    wait_for_jobs(qtbot, window, timeout_ms=600_000)
    assert wizard.run_page.state == "done"
    out = window.context.project.export.output_dir
    request = export_job.request_from(window.context.project)
    serial = out.with_name("in-process")
    export_job.run_export(replace(request, setup=replace(request.setup, scheduler="", output_dir=serial)))
    names = sorted(p.name for p in serial.glob("*.jpg"))
    assert names and names == sorted(p.name for p in out.glob("*.jpg"))
    for name in [*names, "frames.csv"]:
        assert (out / name).read_bytes() == (serial / name).read_bytes(), name


def test_the_time_sources_include_the_telemetry_clock_and_a_new_project_takes_the_clis_default(window):
    from cli.main import build_parser
    from core.project.model import ExportSetup

    combo = window.panel("export").wizard.time_page.source
    offered = {combo.itemData(i): combo.itemText(i) for i in range(combo.count())}
    assert "GoPro GPMF, CAMM" in offered["telemetry"] and "telemetry" in offered["auto"]
    assert "else the file time" in offered["auto"]
    export = build_parser().parse_args(["export", "clip.mp4", "--trajectory", "t.pos", "--rig", "r.json", "-o", "o"])
    assert ExportSetup().time_source == export.time_source == "auto"


def test_the_wizard_keeps_its_width_from_page_to_page(window, qtbot):
    """Long unwrapped lines (the rate page's frame count, the rig line, the run page's status) made a page wider
    than the pane: the wizard changed width between pages and Next moved under the pointer."""
    window.resize(1366, 768)
    panel = window.panel("export")
    window.show_panel("export")
    wizard = panel.wizard
    wizard.restart()
    pane = wizard.width()
    for _ in range(4):
        wait_for_jobs(qtbot, window)
        page = wizard.currentPage()
        for label in page.findChildren(QLabel):
            if label.text() and not label.wordWrap():
                assert label.sizeHint().width() <= pane, f"{label.text()[:60]!r} is wider than the pane"
        assert page.minimumSizeHint().width() <= pane
        wizard.next()
