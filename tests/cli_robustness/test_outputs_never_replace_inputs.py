"""An output that names an input, holds one, or cannot be written is refused before any work, exit 2, one line
naming the output; the inputs keep their bytes (core.fileio.guards, called by cli/main.py for every command)."""
from __future__ import annotations

import os

import pytest

from tests.cli_robustness.conftest import assert_one_line_error, georig, tree_state


def _commands(s, out):
    """Every command that writes, with `out` as its output (a file or a folder)."""
    return {
        "trajectory": ["trajectory", s.pos, "--csv", out],
        "pnp": ["pnp", "--calib", s.calib, "--gcps", s.gcps, "--marks", s.marks, "-o", out],
        "measure": ["measure", "--frames", s.frames, "--calib", s.calib, "--marks", s.marks, "-o", out],
        "rig solve": ["rig", "solve", "--rig", s.rig, "--trajectory", s.pos, "--frames", s.frames, "--gcps", s.gcps,
                      "--marks", s.marks, "-o", out],
        "calibrate": ["calibrate", s.video, "--board", "9x6", "--square", "0.025", "-o", out],
        "calibrate --export-opencv": ["calibrate", s.video, "--board", "9x6", "--square", "0.025", "-o",
                                      s.folder / "new.json", "--export-opencv", out],
        "export": ["export", s.video, "--trajectory", s.pos, "--rig", s.rig, "-o", out, "--overwrite"],
        "accuracy": ["accuracy", "--measured", s.points, "--truth", s.gcps, "-o", out],
        "budget": ["budget", "--rig", s.rig, "--trajectory", s.pos, "--video", s.video, "-o", out],
    }


# (command, the input its output is pointed at)
SAME_FILE = [("trajectory", "pos"), ("pnp", "gcps"), ("pnp", "marks"), ("pnp", "calib"), ("measure", "marks"),
             ("measure", "frames"), ("rig solve", "rig"), ("rig solve", "frames"), ("calibrate", "video"),
             ("calibrate --export-opencv", "video")]


@pytest.fixture
def no_work(monkeypatch):
    """Any command that gets as far as reading its inputs fails the test: outputs are checked first."""
    import cli.main

    def refuse(args):
        raise AssertionError(f"{args.command}: the work started before the outputs were checked")

    real = cli.main.check_command_paths

    def check_then_refuse(args):
        real(args)
        args.run = refuse

    monkeypatch.setattr(cli.main, "check_command_paths", check_then_refuse)


@pytest.mark.parametrize("link", ["same path", "symlink", "hard link", "dot-dot spelling"])
@pytest.mark.parametrize("command, which", SAME_FILE)
def test_an_output_that_is_an_input_is_refused_before_any_work(own_survey, no_work, command, which, link):
    s = own_survey
    target = getattr(s, which)
    out = {"same path": target, "symlink": s.folder / "link", "hard link": s.folder / "hard",
           "dot-dot spelling": target.parent / ".." / target.parent.name / target.name}[link]
    if link == "symlink":
        out.symlink_to(target)
    elif link == "hard link":
        os.link(target, out)
    _refused_and_untouched(s, command, out, "input")


def _refused_and_untouched(s, command, out, *needles) -> None:
    """`command` with output `out`: one line naming it (and `needles`), every file of the survey unchanged."""
    before = tree_state(s.folder)
    assert_one_line_error(georig(*_commands(s, out)[command]), str(out), *needles)
    assert tree_state(s.folder) == before


def test_an_export_folder_that_holds_an_input_is_refused(own_survey, no_work):
    """The export's file names come from the data, and `--overwrite` writes into the folder: no input inside."""
    _refused_and_untouched(own_survey, "export", own_survey.folder, "holds an input")


@pytest.mark.parametrize("command, name", [("accuracy", "accuracy.json"), ("accuracy", "report.md"),
                                           ("budget", "budget.json"), ("budget", "budget_route.csv")])
def test_a_report_folder_may_hold_inputs_but_never_replaces_one(own_survey, no_work, command, name):
    """A report folder receives fixed names: inputs beside them are fine, an input of one of those names is not."""
    s = own_survey
    reports = s.folder / "reports"
    reports.mkdir()
    moved = reports / name
    if command == "accuracy":
        s.points.rename(moved)
        s.points = moved
    else:
        s.pos.rename(moved)
        s.pos = moved
    before = tree_state(s.folder)
    run = georig(*_commands(s, reports)[command])
    assert_one_line_error(run, str(reports), f"by its {name}")
    assert tree_state(s.folder) == before


def test_a_report_beside_its_inputs_is_written(own_survey):
    run = georig("accuracy", "--measured", own_survey.points, "--truth", own_survey.gcps, "-o", own_survey.folder)
    assert run.status == 0, run.err
    assert (own_survey.folder / "report.html").is_file()


@pytest.mark.parametrize("command", ["trajectory", "pnp", "measure", "rig solve", "calibrate", "export", "accuracy",
                                     "budget"])
def test_an_output_under_a_regular_file_is_refused_before_any_work(own_survey, no_work, command):
    s = own_survey
    out = s.marks / "out"  # marks.csv is a file: nothing can be created below it
    run = georig(*_commands(s, out)[command])
    assert_one_line_error(run, str(out), "is a file, not a folder")


@pytest.mark.parametrize("command", ["trajectory", "pnp", "calibrate", "export", "accuracy"])
def test_a_name_longer_than_the_filesystem_allows_is_refused(survey, tmp_path, no_work, command):
    out = tmp_path / ("x" * 300 + ".csv")
    run = georig(*_commands(survey, out)[command])
    assert_one_line_error(run, "304 bytes long", "allows 255")


def test_two_outputs_on_one_path_are_refused(survey, tmp_path, no_work):
    out = tmp_path / "same.json"
    run = georig("calibrate", survey.video, "--board", "9x6", "--square", "0.025", "-o", out, "--export-colmap", out)
    assert_one_line_error(run, str(out), "--output", "--export-colmap")


def test_calibrate_refuses_its_output_before_calibrating(survey, monkeypatch, tmp_path):
    """The issue's case: the output's folder is a file; the calibration must not run first."""
    import core.calibration

    calls = []
    monkeypatch.setattr(core.calibration, "calibrate", lambda *a, **k: calls.append(a))
    out = survey.marks / "calib.json"
    run = georig("calibrate", survey.video, "--board", "9x6", "--square", "0.025", "-o", out)
    assert_one_line_error(run, str(out))
    assert calls == []


def test_an_output_over_the_calibration_a_rig_names_is_refused(own_survey, no_work):
    """The rig's calibration is an input of every command given the rig, though it is not on the command line."""
    _refused_and_untouched(own_survey, "rig solve", own_survey.calib, "input")


def test_a_report_that_cannot_be_finished_leaves_its_folder_as_it_was(survey, tmp_path, monkeypatch):
    import core.accuracy.report as report

    out = tmp_path / "report"
    out.mkdir()
    (out / "accuracy.json").write_text('{"from": "an earlier run"}')
    before = tree_state(out)

    def broken(*args):
        raise OSError(28, os.strerror(28))

    monkeypatch.setattr(report, "html_report", broken)
    run = georig("accuracy", "--measured", survey.points, "--truth", survey.gcps, "-o", out)
    assert run.status == 2 and len(run.err_lines) == 1, run.err
    assert tree_state(out) == before and sorted(p.name for p in tmp_path.iterdir()) == ["report"]
