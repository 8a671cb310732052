"""Every input of every command, replaced by what a careless user gives instead: a path that does not exist, a
folder, an empty file, binary garbage, Latin-1 text. Each is exit 2 and one line naming that path, no traceback,
nothing written, the other inputs unchanged."""
from __future__ import annotations

import errno
import os

import pytest

from tests.cli_robustness.conftest import assert_one_line_error, georig, tree_state


def _commands(s, out):
    """command -> (argv builder from a dict of inputs, the inputs by name)."""
    return {
        "trajectory": (lambda i: ["trajectory", i["pos"], "--csv", out / "e.csv"], {"pos": s.pos}),
        "pnp": (lambda i: ["pnp", "--calib", i["calib"], "--gcps", i["gcps"], "--marks", i["marks"], "-o",
                           out / "p.json"], {"calib": s.calib, "gcps": s.gcps, "marks": s.marks}),
        "measure": (lambda i: ["measure", "--frames", i["frames"], "--calib", i["calib"], "--marks", i["marks"],
                               "-o", out / "points.csv"], {"frames": s.frames, "calib": s.calib, "marks": s.marks}),
        "rig solve": (lambda i: ["rig", "solve", "--rig", i["rig"], "--trajectory", i["pos"], "--frames", i["frames"],
                                 "--gcps", i["gcps"], "--marks", i["marks"], "-o", out / "r.json"],
                      {"rig": s.rig, "pos": s.pos, "frames": s.frames, "gcps": s.gcps, "marks": s.marks}),
        "export": (lambda i: ["export", i["video"], "--trajectory", i["pos"], "--rig", i["rig"], "-o", out / "x"],
                   {"video": s.video, "pos": s.pos, "rig": s.rig}),
        "accuracy": (lambda i: ["accuracy", "--measured", i["points"], "--truth", i["gcps"], "-o", out / "rep"],
                     {"points": s.points, "gcps": s.gcps}),
        "budget": (lambda i: ["budget", "--rig", i["rig"], "--trajectory", i["pos"], "--video", i["video"], "-o",
                              out / "b"], {"rig": s.rig, "pos": s.pos, "video": s.video}),
        "sync": (lambda i: ["sync", i["video"], "--trajectory", i["pos"]], {"video": s.video, "pos": s.pos}),
    }


CASES = [(command, name) for command, names in {
    "trajectory": ["pos"], "pnp": ["calib", "gcps", "marks"], "measure": ["frames", "calib", "marks"],
    "rig solve": ["rig", "pos", "frames", "gcps", "marks"], "export": ["video", "pos", "rig"],
    "accuracy": ["points", "gcps"], "budget": ["rig", "pos", "video"], "sync": ["pos"]}.items() for name in names]

DAMAGE = {
    "missing": None,
    "folder": "folder",
    "empty": b"",
    "binary": bytes(range(256)) * 8,
    "latin-1": "id,easting,northing,height\nrelevé,1,2,3\n".encode("latin-1"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
@pytest.mark.parametrize("command, name", CASES, ids=[f"{c}-{n}" for c, n in CASES])
def test_a_wrong_input_is_one_line_naming_it(survey, tmp_path, command, name, damage):
    build, inputs = _commands(survey, tmp_path / "out")[command]
    bad = tmp_path / ("bad" + inputs[name].suffix)
    content = DAMAGE[damage]
    if content == "folder":
        bad.mkdir()
    elif content is not None:
        bad.write_bytes(content)
    before = tree_state(survey.folder)
    run = georig(*build({**inputs, name: bad}))
    assert_one_line_error(run, str(bad))
    assert not (tmp_path / "out").exists()
    assert tree_state(survey.folder) == before


@pytest.mark.parametrize("code", [errno.EIO, errno.EACCES, errno.EROFS, errno.ENOSPC, errno.EMFILE, errno.ESTALE])
def test_any_system_error_is_one_line_naming_the_file(survey, monkeypatch, code):
    """An OSError the core did not foresee (here from the trajectory reader) still ends in one line."""
    import core.trajectory.reader as reader

    def fail(path, *args, **kwargs):
        raise OSError(code, os.strerror(code), str(path))

    monkeypatch.setattr(reader, "read_trajectory", fail)
    run = georig("trajectory", survey.pos)
    assert_one_line_error(run, str(survey.pos), os.strerror(code))


def test_a_decoding_error_is_one_line_naming_the_file(survey, monkeypatch):
    def fail(path, *args, **kwargs):
        raise UnicodeDecodeError("utf-8", b"\xe9", 0, 1, "invalid continuation byte")

    monkeypatch.setattr("core.trajectory.reader.read_trajectory", fail)
    run = georig("trajectory", survey.pos)
    assert_one_line_error(run, str(survey.pos), "not UTF-8")
