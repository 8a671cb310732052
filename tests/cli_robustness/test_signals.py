"""SIGTERM and SIGHUP end a run like Ctrl-C: cleanup, one line, exit 128 + n, the output folder as it was. Real
`georig` processes, signalled while the export writes (each frame's encoding is slowed so the signal lands
mid-export). Temporaries of killed runs are removed by the next run."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from core.fileio.staging import STAGING_MARK
from tests.cli_robustness.conftest import assert_one_line_error, georig, tree_state

REPO = Path(__file__).resolve().parents[2]

# `georig` with every JPEG taking 0.1 s more, so that a run lasts long enough to be signalled mid-export.
SLOW_GEORIG = (
    "import sys, time\n"
    "import core.export.worker as worker\n"
    "encode = worker.encode_frame\n"
    "def slow(*args):\n"
    "    time.sleep(0.1)\n"
    "    return encode(*args)\n"
    "worker.encode_frame = slow\n"
    "from cli.main import main\n"
    "sys.exit(main(sys.argv[1:]))\n")


def _staging(out: Path) -> list[Path]:
    return [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}{STAGING_MARK}")]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_mid_export_cleans_up_and_exits_128_plus_n(survey, tmp_path, signum):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("from before\n")
    before = tree_state(out)
    process = subprocess.Popen(
        [sys.executable, "-c", SLOW_GEORIG, "export", str(survey.video), "--trajectory", str(survey.pos), "--rig",
         str(survey.rig), "-o", str(out), "--overwrite"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        stages = _staging(out)
        if stages and any(p.suffix == ".jpg" for p in stages[0].iterdir()):
            break
        time.sleep(0.05)
    assert process.poll() is None, process.communicate()
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signum, (process.returncode, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert tree_state(out) == before
    assert _staging(out) == []


def test_overwrite_removes_the_temporaries_of_earlier_runs(survey, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    leftover = out / ".front_000166.jpg.k3j2x9.part"  # what a run killed before this version left
    leftover.write_bytes(b"\xff\xd8 half a JPEG")
    stale_stage = tmp_path / f".out{STAGING_MARK}999999999"  # a staging folder of a process that is gone
    stale_stage.mkdir()
    (stale_stage / "front_000001.jpg").write_bytes(b"\xff\xd8")
    run = georig("export", survey.video, "--trajectory", survey.pos, "--rig", survey.rig, "-o", out, "--overwrite")
    assert run.status == 0, run.err
    assert not leftover.exists() and not stale_stage.exists()
    assert not [p for p in out.iterdir() if p.name.endswith(".part")]
    assert (out / "frames.csv").exists()


def test_temporaries_alone_do_not_make_a_folder_non_empty(survey, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".frames.csv.abc.part").write_text("x")
    run = georig("export", survey.video, "--trajectory", survey.pos, "--rig", survey.rig, "-o", out)
    assert run.status == 0, run.err
    assert not (out / ".frames.csv.abc.part").exists()


def test_a_failed_export_leaves_no_folder_behind(survey, tmp_path, monkeypatch):
    """An error in the middle (here the JPEG encoder) is one line, and the folder that did not exist still does
    not."""
    import core.export.worker as worker

    def broken(job, record, image, maps=None):
        if record.frame_index > 10:
            raise OSError(5, os.strerror(5), str(job.outdir / record.image))
        return record

    monkeypatch.setattr(worker, "encode_frame", broken)
    out = tmp_path / "new" / "out"
    run = georig("export", survey.video, "--trajectory", survey.pos, "--rig", survey.rig, "-o", out)
    line = assert_one_line_error(run, f"{out}: cannot write: Input/output error")
    assert STAGING_MARK not in line
    assert not out.exists() and not (tmp_path / "new").exists(), "the folders this run created are gone"
