"""The app's file writes follow the CLI's rule (core.fileio.guards): never over an input, a clear message (the
dialog shows `GeorigInputError.one_line()`), nothing overwritten. The Qt-free functions behind the dialogs are
tested here; the dialogs themselves catch `GeorigInputError`."""
from __future__ import annotations

import json

import pytest

from core.errors import GeorigInputError
from tests.cli_robustness.conftest import tree_state


def test_the_export_engine_refuses_a_folder_that_holds_its_video(own_survey):
    """What the app's export wizard calls: the rule lives in core, not only in the CLI."""
    from core.export import export_frames
    from core.rig import Rig
    from core.trajectory import read_trajectory

    s = own_survey
    before = tree_state(s.folder)
    with pytest.raises(GeorigInputError, match="holds an input"):
        export_frames([s.video], read_trajectory(s.pos), Rig.load(s.rig), s.folder, overwrite=True)
    assert tree_state(s.folder) == before


def test_saving_a_calibration_over_its_board_video_is_refused(own_survey):
    from app.models.calibration_data import save_calibration

    class Detection:
        source = str(own_survey.video)

    class Result:
        detections = [Detection()]

        def to_document(self):
            return {"format": "georig-calibration"}

    before = own_survey.video.read_bytes()
    with pytest.raises(GeorigInputError, match="names an input"):
        save_calibration(Result(), own_survey.video)
    assert own_survey.video.read_bytes() == before


def test_a_solved_rig_never_replaces_the_rig_it_was_solved_from(own_survey):
    pytest.importorskip("PySide6")
    from app.jobs.rig_solve_job import _solved_rig_path

    solved = own_survey.rig.with_name("rig_solved.json")
    solved.write_text(json.dumps({"format": "georig-rig", "version": 1, "cameras": [{"name": "front"}]}))
    assert _solved_rig_path(own_survey.rig, [own_survey.rig]) == solved
    assert _solved_rig_path(solved, [solved]) == own_survey.rig.with_name("rig_solved_2.json")


def test_the_app_measure_job_refuses_an_output_that_is_its_frames_csv(own_survey):
    from app.jobs.measure_job import measure_marked_points
    from core.project import Mark

    export = own_survey.folder / "export"
    export.mkdir()
    frames = export / "frames.csv"
    frames.write_bytes(own_survey.frames.read_bytes())
    image = export / "front_000001.jpg"
    image.write_bytes(b"\xff\xd8\xff\xd9")
    with pytest.raises(GeorigInputError, match="names an input"):
        measure_marked_points([image], own_survey.calib, [Mark("front_000001.jpg", "G1", 10.0, 10.0)], frames)
    assert frames.read_bytes() == own_survey.frames.read_bytes()
