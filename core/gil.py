"""Threads that share the GIL: a shorter switch interval while a decoder thread and a worker thread both run.

PyAV and OpenCV release the GIL inside their C code, but each decoded frame and each tracking step returns to
Python for a moment; when the other thread holds the GIL in Python (numpy on small arrays), the waiting thread
gets it only when the holder's switch interval runs out, 5 ms by default: longer than decoding a frame. At
0.5 ms the wait is a tenth of that (measured by the mark tracker: decoding beside a busy Python thread took twice
the wall time at 5 ms).
"""
from __future__ import annotations

import sys
from contextlib import contextmanager

SWITCH_INTERVAL_S = 0.0005


@contextmanager
def short_switch_interval(interval_s: float = SWITCH_INTERVAL_S):
    """Python's thread switch interval at most `interval_s` inside the block, restored after."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(min(previous, interval_s))
    try:
        yield
    finally:
        sys.setswitchinterval(previous)
