"""An export on Dask distributed: the same two units of work, on worker processes of this or many machines.

`DaskRunner(client)` is a `core.export.runner.ClipRunner`. Planning: the trajectory interpolator is scattered
once (each worker receives it once, from a peer or the client) and each clip is planned by a task
`plan_one_clip(request, options, interpolator)`. Exporting: one task per clip × camera runs
`core.export.worker.export_clip(job)` and writes the clip's JPEGs straight into the output folder (a path every
worker can read and write: a shared filesystem), each through a temporary name and a rename as in process; the
client gathers the outcomes and writes the manifest entries, frames.csv, the sidecars and export.json
(`core.export.engine`), so the bytes are those of the in-process export.

Faults: a worker that dies mid-clip has its task run again elsewhere by the scheduler (the clip's names and
bytes are the same, so nothing is doubled; the temporaries the dead process left are removed at the end); a
clip that fails (bad input, or its worker died `distributed.scheduler.allowed-failures` times) becomes a
`ClipFailure` and the others go on. On a cancel (the progress token, Ctrl-C, SIGTERM turned into
KeyboardInterrupt) the client sets a Dask `Event` that the tasks poll through their cancel token, waits for
the running clips to stop at their next frame (their frames in flight are finished whole), cancels the queued
ones, and re-raises. At most `IN_FLIGHT_PER_THREAD` tasks per worker thread are submitted at a time
(back-pressure: a fleet's archive is not queued on the scheduler at once).

`open_runner(scheduler, n_workers)`: "local" starts a `LocalCluster` of worker processes on this machine,
"tcp://HOST:PORT" joins a running `dask scheduler`.
"""
from __future__ import annotations

import logging
import os
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass

from core.errors import Cancelled, GeorigInputError
from core.export.planning import plan_one_clip
from core.export.runner import ClipFailure
from core.export.worker import export_clip
from core.export.manifest import remove_clip_temporaries
from core.progress import CancelToken, Progress

CANCEL_POLL_S = 0.5          # how often a task asks the scheduler whether the export was cancelled
CLIENT_POLL_S = 0.1          # how often the client looks at finished tasks and its own cancel token
CANCEL_WAIT_S = 60.0         # how long a cancel waits for running clips to stop before leaving them
IN_FLIGHT_PER_THREAD = 4
LOCAL = "local"
CANCELLED = "cancelled"      # what a task returns when it stopped on the export's cancel


class ClusterCancelToken(CancelToken):
    """A task's cancel token: set once the client has set the Dask `Event` named `event_name` (polled at most
    every CANCEL_POLL_S seconds, so a check per frame costs nothing)."""

    def __init__(self, event_name: str):
        super().__init__()
        self.event_name = event_name
        self._next_poll = 0.0

    def _poll(self) -> None:
        now = time.monotonic()
        if self._event.is_set() or now < self._next_poll:
            return
        self._next_poll = now + CANCEL_POLL_S
        from distributed import Event

        if Event(self.event_name).is_set():
            self.cancel()

    @property
    def cancelled(self) -> bool:
        self._poll()
        return super().cancelled

    def raise_if_cancelled(self) -> None:
        self._poll()
        super().raise_if_cancelled()


@dataclass(frozen=True)
class ClipRun:
    """Where and how long a clip's export task ran (for the per-clip summary)."""

    worker: str
    seconds: float


def _worker_address() -> str:
    from distributed import get_worker

    return get_worker().address


def plan_task(request, options, interpolator, cancel_event: str):
    """Task: plan one clip; returns (PlannedClip, warnings), a ClipFailure on bad input, or CANCELLED."""
    progress = Progress(token=ClusterCancelToken(cancel_event))
    try:
        planned = plan_one_clip(request, options, interpolator, progress)
    except GeorigInputError as exc:
        return ClipFailure(request.clip.path.name, request.clip.camera.name, exc.one_line())
    except Cancelled:
        return CANCELLED
    return planned, progress.warnings


def export_task(job, cancel_event: str):
    """Task: export one clip; returns (ClipOutcome, ClipRun), a ClipFailure on bad input, or CANCELLED."""
    started = time.perf_counter()
    progress = Progress(token=ClusterCancelToken(cancel_event))
    try:
        outcome = export_clip(job, progress)
    except GeorigInputError as exc:
        return ClipFailure(job.video.name, job.camera, exc.one_line())
    except Cancelled:  # a cancel is the client's to report, not a failure in the worker's log
        return CANCELLED
    return outcome, ClipRun(_worker_address(), time.perf_counter() - started)


def _failure_text(exc: BaseException) -> str:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        return "the worker running this clip died each time it was tried (distributed.scheduler.allowed-failures)"
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


class DaskRunner:
    """Plans and exports clips as tasks of a Dask `client` (module docstring)."""

    def __init__(self, client):
        self.client = client
        self.run_id = uuid.uuid4().hex[:12]
        self.cancel_event = f"georig-cancel-{self.run_id}"
        self.runs: dict[tuple[str, str], ClipRun] = {}   # (video path, camera) -> where and how long it ran

    def describe(self) -> str:
        """One line: the scheduler, its workers and the dashboard's address."""
        info = self.client.scheduler_info()
        threads = sum(w.get("nthreads", 1) for w in info["workers"].values())
        try:
            dashboard = self.client.dashboard_link
        except Exception:  # noqa: BLE001 - no dashboard (bokeh missing, or disabled on the scheduler)
            dashboard = "not available"
        return (f"dask: {len(info['workers'])} worker(s), {threads} thread(s) at {info.get('address', '?')}; "
                f"dashboard {dashboard}")

    @property
    def max_in_flight(self) -> int:
        threads = sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values())
        return max(2, IN_FLIGHT_PER_THREAD * max(1, threads))

    def _run(self, tasks: list, progress: Progress, handle) -> None:
        """Submit `tasks` [(index, name, function, args)] at most `max_in_flight` at a time; call
        `handle(index, value | BaseException)` in this process as each finishes."""
        from distributed import as_completed

        queue = list(reversed(tasks))
        limit = self.max_in_flight
        index_of = {}
        running = as_completed()

        def top_up():
            while queue and len(index_of) < limit:
                index, name, function, args = queue.pop()
                future = self.client.submit(function, *args, key=f"{name}-{index}-{self.run_id}", pure=False)
                index_of[future] = index
                running.add(future)

        try:
            top_up()
            while index_of:
                ready = running.next_batch(block=False) if running.has_ready() else []
                for future in ready:
                    index = index_of.pop(future)
                    if future.status == "finished":
                        value = future.result()
                        if isinstance(value, str) and value == CANCELLED:
                            raise Cancelled("cancelled by the user")
                        handle(index, value)
                    else:
                        handle(index, future.exception())
                    future.release()
                top_up()
                progress.check()
                if not ready:
                    time.sleep(CLIENT_POLL_S)
        except BaseException:
            self._cancel(list(index_of))
            raise

    def _cancel(self, futures: list) -> None:
        from distributed import Event, wait

        Event(self.cancel_event, client=self.client).set()
        try:
            wait(futures, timeout=CANCEL_WAIT_S)
        except Exception:  # noqa: BLE001 - a timeout or a lost scheduler: cancel what is left
            pass
        self.client.cancel(futures)

    def plan(self, requests, options, interpolator, progress):
        shared = self.client.scatter(interpolator, hash=False)
        results: dict[int, object] = {}

        def handle(index, value):
            request = requests[index]
            if isinstance(value, BaseException):
                value = ClipFailure(request.clip.path.name, request.clip.camera.name,
                                    f"{request.clip.path}: {_failure_text(value)}")
            results[index] = value
            progress.advance()

        tasks = [(i, "georig-plan", plan_task, (r, options, shared, self.cancel_event))
                 for i, r in enumerate(requests)]
        try:
            self._run(tasks, progress, handle)
        finally:
            self.client.cancel([shared])
        planned = []
        for index in range(len(requests)):  # warnings in clip order, as the in-process export gives them
            value = results[index]
            if isinstance(value, ClipFailure):
                planned.append(value)
                continue
            plan, warnings = value
            for text in warnings:
                progress.warn(text)
            planned.append(plan)
        return planned

    def export(self, jobs, progress, on_clip_done):
        by_index = dict(jobs)

        def handle(index, value):
            job = by_index[index]
            if isinstance(value, BaseException):
                value = ClipFailure(job.video.name, job.camera, f"{job.video}: {_failure_text(value)}")
            if isinstance(value, ClipFailure):
                on_clip_done(index, value)
                return
            outcome, run = value
            for text in outcome.warnings:
                progress.warn(text)
            self.runs[(str(job.video), job.camera)] = run
            on_clip_done(index, outcome)
            progress.advance(len(outcome.written))

        tasks = [(index, "georig-export", export_task, (job, self.cancel_event)) for index, job in jobs]
        try:
            self._run(tasks, progress, handle)
        finally:
            for outdir in {job.outdir for job in by_index.values()}:
                remove_clip_temporaries(outdir, {r.image for job in by_index.values() for r in job.records})


def default_local_workers() -> int:
    """Worker processes of `--scheduler local`: one per core (each exports one clip at a time, decoding on its
    own thread and encoding on `core.export.worker.ENCODE_THREADS`)."""
    return max(1, os.cpu_count() or 1)


@contextmanager
def open_runner(scheduler: str, n_workers: int | None = None, dashboard_address: str | None = ":8787"):
    """A `DaskRunner` on a new LocalCluster ("local") or on the scheduler at "tcp://HOST:PORT"; closed after."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise GeorigInputError("--scheduler needs Dask distributed: pip install 'georig[dask]'") from None
    cluster = None
    if scheduler == LOCAL:
        cluster = LocalCluster(n_workers=n_workers or default_local_workers(), threads_per_worker=1,
                               processes=True, dashboard_address=dashboard_address, silence_logs=logging.ERROR)
        client = Client(cluster)
    elif scheduler.startswith("tcp://"):
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise GeorigInputError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
    else:
        raise GeorigInputError(f"--scheduler must be 'local' or tcp://HOST:PORT, not {scheduler!r}")
    try:
        yield DaskRunner(client)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

