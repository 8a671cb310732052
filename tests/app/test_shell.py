"""The shell: a bad project file is refused in a dialog with the open project left as it was; recent projects
go to the test's own settings; the job runner reports progress, cancels as "cancelled" and shows errors."""
import json
import threading

from core.errors import GeorigInputError
from core.progress import Progress
from core.project import PROJECT_VERSION


def test_newer_or_damaged_project_is_refused_and_the_open_one_stays(window, tmp_path):
    before = window.context.project
    marks_before = list(before.control_points.marks)
    for name, text in (("newer.georig.json", json.dumps({"format": "georig-project", "version": PROJECT_VERSION + 1})),
                       ("damaged.georig.json", '{"format": "georig-project", "version": 1, "export": {"fps": "x"')):
        path = tmp_path / name
        path.write_text(text)
        assert not window.open_project(path)
        assert str(path) in window.context.last_error_dialog.text()
        assert window.context.project is before and before.control_points.marks == marks_before
        assert path.read_text() == text


def test_recent_projects_live_in_the_test_settings(window, demo_project_file, tmp_path, monkeypatch):
    import os

    from app.shell.qt_settings import app_settings, recent_projects

    assert os.environ["GEORIG_CONFIG_DIR"] in app_settings().fileName()
    assert recent_projects(app_settings())[0] == demo_project_file.resolve()
    assert window.recent_menu.actions()[0].text() == str(demo_project_file.resolve())


def test_save_writes_the_project_and_marks_it_clean(window, tmp_path):
    from core.project import SetSetting, load_project

    window.context.push(SetSetting("export", "fps", 3.0))
    assert window.windowTitle().startswith("Georig demo *")
    target = tmp_path / "saved.georig.json"
    assert window._save_to(target)
    assert load_project(target).export.fps == 3.0
    assert window.context.undo_stack.isClean() and "*" not in window.windowTitle()


def test_an_untitled_project_takes_the_name_it_is_saved_under(qtbot, tmp_path):
    from app.shell.qt_main_window import QtMainWindow
    from core.project import load_project

    window = QtMainWindow()
    qtbot.addWidget(window)
    assert window.windowTitle() == "Untitled - Georig"
    target = tmp_path / "day one \u00fc.georig.json"
    assert window._save_to(target)
    assert window.windowTitle() == "day one \u00fc - Georig" and load_project(target).name == "day one \u00fc"
    assert "day one \u00fc (" in window.project_label.text()


def _slow_job(steps: int, release: threading.Event, progress: Progress):
    progress.start(steps, "counting")
    for _ in range(steps):
        release.wait(0.01)
        progress.advance()
    return steps


def test_job_runner_progress_cancel_and_errors(qtbot):
    from app.jobs.qt_worker import JobRunner

    runner = JobRunner()
    seen, done, cancelled, failed = [], [], [], []
    runner.progress.connect(lambda d, t, label: seen.append((d, t)))
    runner.cancelled.connect(cancelled.append)
    runner.failed.connect(lambda label, exc, text: failed.append(exc))
    runner.start("count", _slow_job, 20, threading.Event(), on_done=done.append)
    qtbot.waitUntil(lambda: not runner.busy, timeout=10000)
    assert done == [20] and seen[-1] == (20, 20) and len(seen) <= 21

    job = runner.start("long count", _slow_job, 5000, threading.Event(), on_done=done.append)
    qtbot.waitUntil(lambda: len(seen) > 25, timeout=10000)  # a report per percent: one every 50 steps
    runner.cancel()
    qtbot.waitUntil(lambda: not runner.busy, timeout=10000)
    assert cancelled == ["long count"] and failed == [] and done == [20] and job.token.cancelled

    def bad_input(progress):
        raise GeorigInputError("bad value", "/data/x.pos", line=3)

    runner.start("bad", bad_input)
    qtbot.waitUntil(lambda: not runner.busy, timeout=10000)
    assert len(failed) == 1 and str(failed[0]) == "/data/x.pos:3: bad value"
    runner.shutdown()


def test_a_new_job_of_the_same_kind_cancels_the_running_one(qtbot):
    from app.jobs.qt_worker import JobRunner

    runner = JobRunner()
    done = []
    first = runner.start("read", _slow_job, 100000, threading.Event(), key="trajectory", on_done=done.append)
    runner.start("read", _slow_job, 5, threading.Event(), key="trajectory", on_done=done.append)
    qtbot.waitUntil(lambda: not runner.busy, timeout=20000)
    assert first.token.cancelled and done == [5]
    runner.shutdown()


def test_the_window_fits_a_small_laptop_screen(window):
    """Every panel built: the window can still shrink to a 1366x768 screen."""
    hint = window.minimumSizeHint()
    assert hint.width() <= 1366 and hint.height() <= 700
