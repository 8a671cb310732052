"""Iterating in a background thread: the producer of a sequence runs ahead of its consumer."""
from __future__ import annotations


def prefetched(items, depth: int = 4):
    """Iterate `items` in a background thread, `depth` ahead, so that producing them (rendering, decoding: numpy,
    OpenCV and PyAV release the GIL) overlaps consuming them. Order is kept, and an exception in the producer is
    raised in the consumer."""
    import queue
    import threading

    buffer: queue.Queue = queue.Queue(maxsize=depth)
    done = object()
    stop = threading.Event()

    def produce():
        try:
            for item in items:
                if stop.is_set():
                    return
                buffer.put(item)
            buffer.put(done)
        except BaseException as exc:  # handed to the consumer, which re-raises it
            buffer.put(exc)

    worker = threading.Thread(target=produce, daemon=True)
    worker.start()
    try:
        while True:
            item = buffer.get()
            if item is done:
                return
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()
        while worker.is_alive():
            try:
                buffer.get_nowait()
            except queue.Empty:
                worker.join(timeout=0.05)
