"""Thread settings for a decoder thread and a worker thread sharing the machine, set for a block and restored.

- `short_switch_interval()`: Python's thread switch interval at most 0.5 ms. PyAV and OpenCV release the GIL
  inside their C code, but each decoded frame and each tracking step returns to Python for a moment; when the
  other thread holds the GIL in Python, the waiting thread gets it only when the holder's interval runs out
  (5 ms by default). The mark tracker, whose tracking holds the GIL through most of its work (numpy on small
  arrays), decoded its clip in half the wall time with it, on the loaded machine. The board tracker, which
  spends most of its time in OpenCV, does not use it: on the quiet machine its decode-and-track pass took 1.01-1.17
  s of wall time at 5 ms against 1.14-1.24 s at 0.5 ms (more GIL hand-overs).
- `blas_single_threaded()`: OpenBLAS (numpy's) on one thread, unless the user chose otherwise; called by the
  command line and the app before numpy is imported. Georig's parallelism is its own threads (a decoder beside a
  tracker, the export's encoders); its linear algebra is on small matrices (a refinement's per-view blocks:
  core/calibration/refine.py). OpenBLAS's threads only spin beside them: on the bench's board video
  (bench/calibrate_video.py prints the start-up's CPU and the calibration's; OPENBLAS_NUM_THREADS=2 before it
  gives the other case) the imports took 0.44 s of CPU with them and 0.24 s without, and the whole calibration
  2.3-2.6 s against 2.2-2.4 s.
- `opencv_single_threaded()`: OpenCV's own worker threads off. Where the caller already runs OpenCV on its own
  threads beside a decoder, OpenCV's threads only compete for the same cores (board tracking: 1.72-1.88 s of CPU
  against 2.00-2.17 s with OpenCV's default of one thread per core).
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager

SWITCH_INTERVAL_S = 0.0005


def blas_single_threaded() -> None:
    """OPENBLAS_NUM_THREADS=1 unless it is set already: effective only when numpy has not been imported yet."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@contextmanager
def short_switch_interval(interval_s: float = SWITCH_INTERVAL_S):
    """Python's thread switch interval at most `interval_s` inside the block, restored after."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(min(previous, interval_s))
    try:
        yield
    finally:
        sys.setswitchinterval(previous)


@contextmanager
def opencv_single_threaded():
    """OpenCV's thread count 1 inside the block, restored after."""
    import cv2

    previous = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(previous)
