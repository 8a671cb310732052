"""`georig export --scheduler` (issue 19): the serial export's bytes from a LocalCluster and from a loopback
`dask scheduler` + `dask worker` pair; a clip on bad input fails alone; a worker killed mid-clip; Ctrl-C, then
`--resume`; the manifest's hashes, not file existence, decide what is complete.

Clusters use worker processes on 127.0.0.1 only, without dashboards; nothing here asserts a time.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from cli.main import main
from core.errors import Cancelled
from core.export import export_frames
from core.export.manifest import MANIFEST_DIR
from core.fileio.staging import STAGING_MARK, StagedFolder, find_staging
from core.progress import Progress
from core.rig import Rig
from core.trajectory import read_trajectory
from tests.export.conftest import teslacam_tree_from

pytest.importorskip("distributed")
from distributed.diagnostics.plugin import WorkerPlugin  # noqa: E402

# The session's rendered drives are shared: keep these tests on one xdist worker.
pytestmark = pytest.mark.xdist_group("export")

REPO = Path(__file__).resolve().parents[2]
CLUSTER_TIMEOUT_S = 300  # generous: the machine is shared; no assertion is about time


def _tree_files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_same_bytes(folder: Path, reference: Path, ignore: tuple[str, ...] = ()) -> None:
    got = {k: v for k, v in _tree_files(folder).items() if k not in ignore}
    expected = {k: v for k, v in _tree_files(reference).items() if k not in ignore}
    assert sorted(got) == sorted(expected)
    differing = [name for name in expected if got[name] != expected[name]]
    assert not differing, differing[:5]
    assert sum(name.endswith(".jpg") for name in got) > 0


def _no_temporaries(folder: Path) -> bool:
    """No temporary in `folder`, and no staging folder beside it."""
    return not [p for p in folder.iterdir() if p.name.startswith(".")] and not find_staging(folder)


@pytest.fixture(scope="module")
def teslacam_tree(teslacam_folder, tmp_path_factory):
    """The car's layout (RecentClips and an event folder with copies), a .pos trajectory, the serial export."""
    from core.trajectory.writers import write_rtklib_pos

    truth, flat, parts = teslacam_folder
    base = tmp_path_factory.mktemp("dask_tree")
    root = base / "TeslaCam"
    teslacam_tree_from(flat, root)
    trajectory = write_rtklib_pos(base / "trajectory.pos", truth.trajectory(), time_scale="GPST")
    args = [str(root), "--trajectory", str(trajectory), "--rig", str(parts[0].rig_json), "--fps", "5"]
    serial = base / "serial"
    assert main(["export", *args, "-o", str(serial)]) == 0
    return args, serial, base


@pytest.fixture(scope="module")
def four_clips(turn_drive, tmp_path_factory):
    """Four copies of the 20 s 320x240 drive in folders of their own (same file name: names made unique), and
    their serial export at 18 fps (360 frames a clip: long enough to be caught mid-clip)."""
    truth, paths = turn_drive
    base = tmp_path_factory.mktemp("four_clips")
    videos = []
    for k in range(4):
        folder = base / f"run{k}"
        folder.mkdir()
        videos.append(Path(shutil.copy2(paths.videos["front"], folder / "front.mp4")))
    options = dict(fps=18.0)
    serial = base / "serial"
    trajectory = read_trajectory(paths.trajectory_pos)  # as the CLI reads it: the bytes must be the CLI's
    export_frames(videos, trajectory, Rig.load(paths.rig_json), serial, **options)
    return videos, options, serial, trajectory


def test_local_cluster_gives_the_serial_bytes_of_a_teslacam_tree(teslacam_tree, tmp_path, capsys):
    args, serial, _ = teslacam_tree
    out = tmp_path / "dask"
    capsys.readouterr()
    assert main(["export", *args, "-o", str(out), "--scheduler", "local", "--workers", "2"]) == 0
    stdout = capsys.readouterr().out
    assert_same_bytes(out, serial)  # JPEGs, frames.csv (same rows, same order), sidecars, export.json, manifest
    assert "dask: 2 worker(s)" in stdout and "dashboard" in stdout
    clip_lines = [line for line in stdout.splitlines() if " s on tcp://127.0.0.1:" in line]
    assert len(clip_lines) == 4 and all("20 frames" in line for line in clip_lines)
    assert _no_temporaries(out)


def _truncated_without_index(source: Path, target: Path) -> Path:
    target.parent.mkdir(parents=True)
    data = source.read_bytes()
    target.write_bytes(data[: len(data) // 2])  # the MP4 index (moov) is at the end: it is gone
    return target


@pytest.fixture
def loopback_cluster(tmp_path):
    """`dask scheduler` and `dask worker` (2 processes) as a user starts them, on 127.0.0.1."""
    from distributed import Client

    dask = Path(sys.executable).parent / "dask"
    if not dask.exists():
        pytest.skip("the dask command is not installed next to this Python")
    scheduler_file = tmp_path / "scheduler.json"
    logs = open(tmp_path / "cluster.log", "w")
    scheduler = subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(scheduler_file)], stdout=logs, stderr=logs)
    worker = None
    try:
        deadline = time.monotonic() + CLUSTER_TIMEOUT_S
        while not scheduler_file.exists() and time.monotonic() < deadline and scheduler.poll() is None:
            time.sleep(0.2)
        worker = subprocess.Popen([str(dask), "worker", "--scheduler-file", str(scheduler_file), "--nworkers", "2",
                                   "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
                                  stdout=logs, stderr=logs, cwd=tmp_path)
        with Client(scheduler_file=str(scheduler_file), timeout=CLUSTER_TIMEOUT_S) as client:
            client.wait_for_workers(2, timeout=CLUSTER_TIMEOUT_S)
            address = client.scheduler.address
        yield address
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
        for process in (worker, scheduler):
            if process is not None:
                try:
                    process.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    process.kill()
        logs.close()


@pytest.mark.slow
def test_loopback_scheduler_and_workers_give_the_serial_bytes_and_a_bad_clip_fails_alone(
        teslacam_tree, loopback_cluster, turn_drive, tmp_path, capsys):
    args, serial, _ = teslacam_tree
    _, paths = turn_drive
    broken = _truncated_without_index(paths.videos["front"], tmp_path / "broken" / "front.mp4")
    out = tmp_path / "dask"
    capsys.readouterr()
    assert main(["export", args[0], str(broken), *args[1:], "-o", str(out), "--scheduler", loopback_cluster]) == 2
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines() if line.startswith("georig: error:")]
    assert len(errors) == 1 and str(broken) in errors[0]
    assert "1 clip(s) FAILED" in captured.out
    # The four good clips: the serial export's bytes; export.json names the failed clip.
    assert_same_bytes(out, serial, ignore=("export.json",))
    import json

    document = json.loads((out / "export.json").read_text())
    assert [f["video"] for f in document["failed"]] == ["front.mp4"]
    assert document["clips"] == json.loads((serial / "export.json").read_text())["clips"]
    assert _no_temporaries(out)


class KillOnceMidClip(WorkerPlugin):
    """A Dask worker plugin: the first worker to start an export task dies (SIGKILL, as a crashed machine) once
    its clip has written a few JPEGs into `outdir` (the export's staging folder). `flag` records which task and
    worker it was; later workers do nothing."""

    name = "georig-test-kill-once"

    def __init__(self, flag: Path, outdir: Path, after_jpegs: int = 5):
        self.flag, self.outdir, self.after_jpegs = str(flag), str(outdir), after_jpegs

    def setup(self, worker):
        self.worker = worker

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and "georig-export" in str(key) and not os.path.exists(self.flag):
            threading.Thread(target=self._kill_mid_clip, args=(str(key),), daemon=True).start()

    def _jpegs(self) -> int:
        return sum(name.endswith(".jpg") for name in os.listdir(self.outdir))

    def _kill_mid_clip(self, key: str) -> None:
        before = self._jpegs()
        while self._jpegs() < before + self.after_jpegs:
            time.sleep(0.001)
        try:
            fd = os.open(self.flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY)  # one kill in the whole cluster
        except FileExistsError:
            return
        os.write(fd, f"{key} {self.worker.address} {self._jpegs()}".encode())
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.slow
def test_a_worker_killed_mid_clip_has_its_clip_redone_elsewhere(four_clips, turn_drive, tmp_path):
    import cloudpickle
    from distributed import Client, LocalCluster

    from core.export.distributed import DaskRunner

    _, paths = turn_drive
    videos, options, serial, trajectory = four_clips
    out = tmp_path / "dask"
    out.mkdir()
    flag = tmp_path / "killed.txt"
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the plugin travels to the workers by value
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as cluster, Client(cluster, timeout=CLUSTER_TIMEOUT_S) as client:
        client.register_plugin(KillOnceMidClip(flag, StagedFolder(out).path))  # where this process stages
        runner = DaskRunner(client)
        result = export_frames(videos, trajectory, Rig.load(paths.rig_json), out, runner=runner,
                               **options)
    key, killed_worker, jpegs_at_kill = flag.read_text().split()
    clip_index = int(key.split("-")[2])
    # The kill came mid-clip, and that clip was finished by another worker process.
    assert 0 < int(jpegs_at_kill) < 4 * 360
    finished_on = runner.runs[(str(result.clips[clip_index].path), "front")].worker
    assert finished_on != killed_worker
    assert not result.failed and len(result.clips) == 4
    assert_same_bytes(out, serial)  # nothing partial, nothing doubled
    assert _no_temporaries(out)


def _args(videos, options, out):
    return ["export", *map(str, videos), "--fps", str(options["fps"]), "-o", str(out)]


def _manifest_entries(out: Path) -> list[Path]:
    folder = out / MANIFEST_DIR
    return sorted(folder.glob("*.json")) if folder.is_dir() else []


@pytest.mark.slow
def test_ctrl_c_on_a_cluster_export_then_resume(four_clips, turn_drive, tmp_path):
    """SIGINT once the first clip is complete: the CLI stops the cluster's work (exit 130); the output folder is
    as it was (absent) and the staging folder beside it holds whole files only, its manifest the complete clips;
    `--resume` keeps the complete clips (their files untouched) and gives the serial export's bytes."""
    _, paths = turn_drive
    videos, options, serial, _ = four_clips
    out = tmp_path / "dask"
    common = ["--trajectory", str(paths.trajectory_pos), "--rig", str(paths.rig_json), "--scheduler", "local",
              "--workers", "1"]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    process = subprocess.Popen([sys.executable, "-m", "cli.main", *_args(videos, options, out), *common],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)
    deadline = time.monotonic() + CLUSTER_TIMEOUT_S
    staging = out.with_name(f".{out.name}{STAGING_MARK}{process.pid}")  # where that process stages
    while not _manifest_entries(staging) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=CLUSTER_TIMEOUT_S)
    assert process.returncode == 130, err
    assert "--resume" in err and str(staging) in err
    assert not out.exists()
    complete = _manifest_entries(staging)
    assert 1 <= len(complete) < 4
    assert not [p for p in staging.iterdir() if p.name.startswith(".")]  # no temporary
    assert all(p.read_bytes()[-2:] == b"\xff\xd9" for p in staging.glob("*.jpg"))
    kept = {p.name: p.stat().st_mtime_ns for p in staging.glob("*.jpg")}
    assert main([*_args(videos, options, out), *common, "--resume"]) == 0
    assert_same_bytes(out, serial)
    assert _no_temporaries(out)
    # At least the complete clip's JPEGs were not written again.
    untouched = [name for name, mtime in kept.items() if (out / name).stat().st_mtime_ns == mtime]
    assert len(untouched) >= 360 * len(complete)


@pytest.mark.slow
def test_resume_redoes_only_the_clips_that_are_not_complete_by_their_hashes(four_clips, turn_drive, tmp_path):
    """In process: cancel during the third clip, spoil one JPEG of the first clip, resume: clips 1 (hash) and
    3, 4 (not complete) are redone, clip 2 is kept as it was; the result is the serial export's bytes."""
    _, paths = turn_drive
    videos, options, serial, trajectory = four_clips
    out = tmp_path / "out"
    progress = Progress()

    def cancel_in_third_clip(done, total, label):
        if label == "exporting" and done >= 2 * 360 + 50:
            progress.token.cancel()

    progress.on_update = cancel_in_third_clip
    rig = Rig.load(paths.rig_json)
    with pytest.raises(Cancelled):
        export_frames(videos, trajectory, rig, out, progress=progress, **options)
    assert not out.exists()  # the output folder is as it was; the complete clips wait beside it
    (staging,) = find_staging(out)
    assert len(_manifest_entries(staging)) == 2
    first, second = sorted(staging.glob("front_*.jpg")), sorted(staging.glob("clip002_*.jpg"))
    assert len(first) == len(second) == 360
    spoiled = bytearray(first[100].read_bytes())
    spoiled[len(spoiled) // 2] ^= 0xFF  # same size, same name: only the hash can tell
    first[100].write_bytes(bytes(spoiled))
    mtimes = {p.name: p.stat().st_mtime_ns for p in first + second}
    time.sleep(0.01)
    warnings = []
    result = export_frames(videos, trajectory, rig, out, resume=True,
                           progress=Progress(on_warning=warnings.append), **options)
    assert any("1 of 4 clips are complete" in w for w in warnings)
    assert all((out / p.name).stat().st_mtime_ns == mtimes[p.name] for p in second)
    assert all((out / p.name).stat().st_mtime_ns != mtimes[p.name] for p in first)
    assert result.frames_written == 4 * 360
    assert_same_bytes(out, serial)
    assert _no_temporaries(out)
    # Resuming a finished export redoes nothing (every clip's hashes match) and leaves the same bytes.
    warnings.clear()
    export_frames(videos, trajectory, rig, out, resume=True, progress=Progress(on_warning=warnings.append),
                  **options)
    assert any("4 of 4 clips are complete" in w for w in warnings)
    assert_same_bytes(out, serial)


def test_resume_refuses_a_folder_without_a_manifest(turn_drive, tmp_path, capsys):
    _, paths = turn_drive
    videos, options = [paths.videos["front"]], {"fps": 5.0}
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    args = [*_args(videos, options, out), "--trajectory", str(paths.trajectory_pos), "--rig", str(paths.rig_json),
            "--resume"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nothing to resume" in err and str(out) in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
