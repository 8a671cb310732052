"""Files Georig writes get the user's umask, like any program's (mkstemp alone gives 0600 whatever it is)."""
from __future__ import annotations

import os
import stat

import pytest

from core.fileio import atomic_write_text, current_umask
from tests.cli_robustness.conftest import georig


@pytest.fixture(params=[0o022, 0o027, 0o002])
def umask(request):
    previous = os.umask(request.param)
    yield request.param
    os.umask(previous)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_current_umask_reads_without_changing_it(umask):
    assert current_umask() == umask
    assert current_umask() == umask


def test_atomic_writes_follow_the_umask(umask, tmp_path):
    path = atomic_write_text(tmp_path / "a.txt", "x")
    assert _mode(path) == 0o666 & ~umask
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert _mode(path) == _mode(plain)


def test_every_file_of_an_export_and_its_folder_follow_the_umask(umask, survey, tmp_path):
    out = tmp_path / "out"
    run = georig("export", survey.video, "--trajectory", survey.pos, "--rig", survey.rig, "-o", out)
    assert run.status == 0, run.err
    files = [p for p in out.rglob("*") if p.is_file()]
    assert len(files) > 20
    assert {_mode(p) for p in files} == {0o666 & ~umask}
    assert _mode(out) == 0o777 & ~umask


def test_command_outputs_follow_the_umask(umask, survey, tmp_path):
    csv = tmp_path / "epochs.csv"
    assert georig("trajectory", survey.pos, "--csv", csv).status == 0
    report = tmp_path / "report"
    assert georig("accuracy", "--measured", survey.points, "--truth", survey.gcps, "-o", report).status == 0
    assert {_mode(p) for p in [csv, *report.iterdir()]} == {0o666 & ~umask}
