"""Bad luck with the disk: full (ENOSPC) or read-only (EROFS). One line naming the output, exit 2, the output
folder exactly as it was before the run, the space the export needed. Real small tmpfs mounts where the test
runs as root (skipped elsewhere), and a monkeypatched ENOSPC that runs everywhere."""
from __future__ import annotations

import errno
import os
import subprocess

import pytest

from tests.cli_robustness.conftest import assert_one_line_error, georig, tree_state


@pytest.fixture
def mount_tmpfs(tmp_path):
    """mount(size_kb, read_only) -> a fresh tmpfs folder; unmounted after the test."""
    mounted = []

    def mount(size_kb: int, read_only: bool = False):
        point = tmp_path / f"mnt{len(mounted)}"
        point.mkdir()
        options = f"size={size_kb}k" + (",ro" if read_only else "")
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.decode().strip() or 'not root'})")
        mounted.append(point)
        return point

    yield mount
    for point in mounted:
        subprocess.run(["umount", "-l", str(point)], capture_output=True)


def _export(s, out, *extra):
    return georig("export", s.video, "--trajectory", s.pos, "--rig", s.rig, "-o", out, *extra)


def test_export_onto_a_full_disk_leaves_the_folder_as_it_was(survey, mount_tmpfs):
    disk = mount_tmpfs(160)  # the export needs ~400 kB of JPEGs
    out = disk / "out"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own file\n")
    before = tree_state(out)
    run = _export(survey, out, "--overwrite")
    line = assert_one_line_error(run, str(out), "no space left", "needs about", "kB", "free")
    assert tree_state(out) == before
    assert sorted(p.name for p in disk.iterdir()) == ["out"], "the staging folder is gone"
    assert "Traceback" not in run.err and line.count("georig") == 1


def test_full_disk_in_a_single_file_writer_is_one_line(survey, mount_tmpfs):
    disk = mount_tmpfs(4)
    (disk / "filler").write_bytes(b"\0" * 4096)
    out = disk / "epochs.csv"
    run = georig("trajectory", survey.pos, "--csv", out)
    assert_one_line_error(run, str(out), "No space left on device")
    assert sorted(p.name for p in disk.iterdir()) == ["filler"], "no temporary left"


def test_export_full_disk_monkeypatched(survey, tmp_path, monkeypatch):
    """The same rule without a mount: the 6th file write fails with ENOSPC."""
    import core.fileio

    real_fsync, calls = os.fsync, []

    def fsync(fd):
        calls.append(fd)
        if len(calls) >= 6:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(core.fileio.os, "fsync", fsync)
    out = tmp_path / "out"
    run = _export(survey, out)
    assert_one_line_error(run, str(out), "no space left", "of 30 frames", "needs about")
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["trajectory", "export", "pnp", "accuracy"])
def test_a_read_only_filesystem_is_refused_before_any_work(survey, mount_tmpfs, command):
    disk = mount_tmpfs(64, read_only=True)
    s = survey
    argv = {"trajectory": ["trajectory", s.pos, "--csv", disk / "e.csv"],
            "export": ["export", s.video, "--trajectory", s.pos, "--rig", s.rig, "-o", disk / "out"],
            "pnp": ["pnp", "--calib", s.calib, "--gcps", s.gcps, "--marks", s.marks, "-o", disk / "p.json"],
            "accuracy": ["accuracy", "--measured", s.points, "--truth", s.gcps, "-o", disk / "report"]}[command]
    run = georig(*argv)
    assert_one_line_error(run, str(disk), "Read-only file system")
    assert run.out == ""


def test_a_command_with_several_outputs_replaces_all_or_none(tmp_path, monkeypatch):
    """calibrate -o and its copies: a full disk on the last one leaves the earlier ones as they were."""
    import core.calibration.formats as formats

    out, colmap, metashape = tmp_path / "cam.json", tmp_path / "cameras.txt", tmp_path / "cam.xml"
    out.write_text('{"from": "an earlier run"}')
    before = tree_state(tmp_path)

    def full(path, camera):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(formats, "write_metashape_xml", full)
    run = georig("calibrate", "--spec-sheet", "4.0", "6.17", "4.55", "4000", "3000", "-o", out, "--export-colmap",
                 colmap, "--export-metashape", metashape)
    assert_one_line_error(run, str(metashape), "No space left on device")
    assert tree_state(tmp_path) == before, "cam.json not replaced, cameras.txt not written, no temporary left"
    monkeypatch.undo()
    run = georig("calibrate", "--spec-sheet", "4.0", "6.17", "4.55", "4000", "3000", "-o", out, "--export-colmap",
                 colmap, "--export-metashape", metashape)
    assert run.status == 0, run.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam.json", "cam.xml", "cameras.txt"]
