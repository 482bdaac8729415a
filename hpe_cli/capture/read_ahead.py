"""Work on frames done by a thread ahead of the one that uses it.

`track` and `calibrate` read each frame and run the per-frame pipeline on it in this thread,
and the model, the calibration and the writing in the caller's. Much of both runs in code
that releases the GIL (OpenCV's decoders and filters, SciPy's trees and graphs, NumPy on
whole images), so with two or more cores they overlap; the order of frames is kept.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterable, Iterator
from typing import TypeVar

from hpe_cli.core.cpus import usable_cores

T = TypeVar("T")

DEFAULT_DEPTH = 4  # frames read ahead (a 640×480 float32 frame is 1.2 MB)


def read_ahead(
    items: Iterable[T], depth: int = DEFAULT_DEPTH, threads: bool | None = None
) -> Iterator[T]:
    """`items` in order, produced by a reader thread up to `depth` ahead of the consumer.

    An exception raised by the reader (a damaged frame, an unreadable file) is raised in the
    consumer at the item where it happened. When the consumer stops early (an error, Ctrl-C,
    `close()` of the generator) the reader stops too and is joined. `threads` None: a thread
    only when the process may use more than one core (with one, the thread would only add
    switching); False: read in the caller's thread."""
    if threads is None:
        threads = usable_cores() > 1
    if not threads or depth < 1:
        yield from items
        return
    done = object()
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(x) -> bool:
        while not stop.is_set():
            try:
                q.put(x, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def reader() -> None:
        try:
            for x in items:
                if not put((x, None)):
                    return
        except BaseException as e:  # noqa: BLE001  (handed to the consumer, raised there)
            put((done, e))
            return
        put((done, None))

    t = threading.Thread(target=reader, name="hpe-read-ahead", daemon=True)
    t.start()
    try:
        while True:
            x, err = q.get()
            if x is done:
                if err is not None:
                    raise err
                return
            yield x
    finally:
        stop.set()
        while t.is_alive():
            try:  # let a reader blocked on a full queue see the stop
                q.get_nowait()
            except queue.Empty:
                pass
            t.join(timeout=0.05)


__all__ = ["read_ahead"]
