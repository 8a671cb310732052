"""The one worker adapter: runs a core function off the GUI thread with a `core.progress.Progress`.

Orange's pattern: the work is a plain function `fn(*args, progress=Progress)`; `JobRunner.start` runs it on a
small pool of Python worker threads, re-emits progress through queued signals (only when the rounded percentage or the
label changes), and calls `on_done(result)` on the GUI thread. `Cancelled` raised by the core arrives as
`cancelled`, never as an error; any other exception as `failed(exc)`. Starting a new job cancels the running one
of the same kind (`key`), whose late results are then dropped.

The workers are long-lived Python threads (`concurrent.futures`), not QThreadPool's: PySide gives a QRunnable
a fresh Python thread state per run, which throws away thread-local state that the core's libraries keep (PROJ
contexts in pyproj), and that crashed the suite intermittently. Qt signals emitted from these threads reach the
GUI thread as queued connections.
"""
from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Any, Callable

import threading
from concurrent.futures import ThreadPoolExecutor

from PySide6.QtCore import QObject, Signal, Slot

from core.errors import Cancelled
from core.progress import CancelToken, Progress


class _JobSignals(QObject):
    progress = Signal(int, int, str)   # done, total (-1 unknown), label
    warning = Signal(str)
    finished = Signal(object)          # the function's result
    failed = Signal(object, str)       # the exception, its traceback text
    cancelled = Signal()


def _run(fn: Callable, args: tuple, kwargs: dict, progress: Progress, signals: "_JobSignals") -> None:
    """The body of a job on a worker thread: every outcome becomes a signal."""
    try:
        result = fn(*args, progress=progress, **kwargs)
    except Cancelled:
        signals.cancelled.emit()
    except Exception as exc:  # every failure goes to the GUI as a message; nothing is swallowed
        signals.failed.emit(exc, traceback.format_exc())
    else:
        signals.finished.emit(result)


@dataclass
class Job:
    """A running or finished job: its label and cancel token."""

    label: str
    token: CancelToken
    signals: _JobSignals
    active: bool = True


class JobRunner(QObject):
    """Runs jobs on a small thread pool. A job has a `key` (default: its label): starting a job cancels the
    running job of the same key (re-reading a trajectory drops the stale read; a new export replaces the old).
    The runner's signals describe the most recently started job; `idle` fires when none is running."""

    started = Signal(str)               # label
    progress = Signal(int, int, str)    # done, total (-1 unknown), label
    warning = Signal(str)
    succeeded = Signal(str)             # label
    failed = Signal(str, object, str)   # label, exception, traceback
    cancelled = Signal(str)             # label
    idle = Signal()                     # no job is running any more

    def __init__(self, parent: QObject | None = None, threads: int = 2):
        super().__init__(parent)
        self.pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="georig-job")
        self._all_done = threading.Condition()
        self._unfinished = 0  # functions still running on a worker (finished ones may not be signalled yet)
        self.running: dict[str, Job] = {}   # the current job of each key
        self.alive: set[int] = set()         # ids of jobs whose function has not returned (replaced ones too)
        self.latest: Job | None = None
        self._signals: list[_JobSignals] = []

    @property
    def busy(self) -> bool:
        return bool(self.alive)

    def start(self, label: str, fn: Callable, *args: Any, key: str | None = None,
              on_done: Callable[[Any], None] | None = None,
              on_failed: Callable[[BaseException], None] | None = None, **kwargs: Any) -> Job:
        """Run `fn(*args, progress=..., **kwargs)` in the worker; `on_done(result)` runs on the GUI thread."""
        key = key or label
        previous = self.running.get(key)
        if previous is not None:
            previous.token.cancel()
        token = CancelToken()
        # Kept by the runner for its lifetime, so that a worker thread dropping its reference never destroys a
        # QObject of the GUI thread.
        signals = _JobSignals()
        self._signals.append(signals)
        job = Job(label=label, token=token, signals=signals)
        last = {"key": None}

        def on_update(done: int, total: int | None, text: str) -> None:
            # runs in the worker thread: emit only when what the user sees changes
            percent = int(100 * done / total) if total else done
            if (percent, text) != last["key"]:
                last["key"] = (percent, text)
                signals.progress.emit(done, -1 if total is None else total, text)

        progress = Progress(on_update=on_update, on_warning=signals.warning.emit, token=token)

        def finish() -> bool:
            """Forget the job; True if its result still matters (no newer job of its key replaced it). A job that
            returned although Cancel was pressed meanwhile did all its work: its result is shown."""
            current = self.running.get(key) is job
            if current:
                del self.running[key]
            job.active = False
            self.alive.discard(id(job))
            if not self.alive:
                self.idle.emit()
            return current

        def done(result: Any) -> None:
            if finish():
                self.succeeded.emit(label)
                if on_done is not None:
                    try:
                        on_done(result)
                    except Exception as exc:  # a bug in showing the result: a message, not a silent traceback
                        self.failed.emit(label, exc, traceback.format_exc())

        def failed(exc: BaseException, text: str) -> None:
            if finish():
                self.failed.emit(label, exc, text)
                if on_failed is not None:
                    on_failed(exc)

        def cancelled() -> None:
            replaced = self.running.get(key) is not job
            finish()
            if not replaced:
                self.cancelled.emit(label)

        signals.progress.connect(lambda d, t, text: self.progress.emit(d, t, text) if self.latest is job else None)
        signals.warning.connect(self.warning.emit)
        signals.finished.connect(done)
        signals.failed.connect(failed)
        signals.cancelled.connect(cancelled)
        self.running[key] = job
        self.alive.add(id(job))
        self.latest = job
        self.started.emit(label)
        with self._all_done:
            self._unfinished += 1
        self.pool.submit(self._body, fn, args, kwargs, progress, signals)
        return job

    @Slot()
    def cancel(self) -> None:
        """Ask every running job to stop; each raises `Cancelled` at its next `advance`."""
        for job in self.running.values():
            job.token.cancel()

    def _body(self, fn, args, kwargs, progress, signals) -> None:
        try:
            _run(fn, args, kwargs, progress, signals)
        finally:
            with self._all_done:
                self._unfinished -= 1
                self._all_done.notify_all()

    def shutdown(self) -> None:
        """Cancel what runs and let the worker threads end once it has stopped (window closed)."""
        self.cancel()
        self.pool.shutdown(wait=False, cancel_futures=True)

    def wait(self, msecs: int = -1) -> bool:
        """Block until no job function is running (tests, screenshots, shutdown); False on timeout."""
        with self._all_done:
            return self._all_done.wait_for(lambda: self._unfinished == 0, None if msecs < 0 else msecs / 1000.0)
