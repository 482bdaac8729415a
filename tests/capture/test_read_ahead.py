"""Frames read ahead by a thread: the same frames in the same order, a reader's error raised
where it happened, and no thread left behind when the consumer stops early."""

import threading
from pathlib import Path

import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.capture.read_ahead import read_ahead

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _readers() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "hpe-read-ahead"]


def test_a_capture_read_ahead_gives_its_frames_in_order_and_unchanged():
    with open_capture(SAMPLES / "gestures") as cap:
        direct = [(fr.index, fr.timestamp_s, fr.depth_m) for fr in cap]
        ahead = [(fr.index, fr.timestamp_s, fr.depth_m) for fr in read_ahead(cap, threads=True)]
    assert [a[:2] for a in ahead] == [d[:2] for d in direct]
    assert all(np.array_equal(a[2], d[2]) for a, d in zip(ahead, direct, strict=True))


def test_a_readers_error_is_raised_after_the_items_before_it():
    def items():
        yield from range(3)
        raise ValueError("frame 3 is damaged")

    got = []
    with pytest.raises(ValueError, match="frame 3 is damaged"):
        for x in read_ahead(items(), depth=2, threads=True):
            got.append(x)
    assert got == [0, 1, 2]
    assert not _readers()


def test_a_consumer_that_stops_early_stops_the_reader():
    def endless():
        i = 0
        while True:
            yield i
            i += 1

    gen = read_ahead(endless(), depth=3, threads=True)
    assert [next(gen) for _ in range(5)] == [0, 1, 2, 3, 4]
    gen.close()
    assert not _readers()


def test_without_threads_the_items_are_read_in_the_callers_thread():
    seen = []

    def items():
        for i in range(3):
            seen.append(threading.current_thread().name)
            yield i

    assert list(read_ahead(items(), threads=False)) == [0, 1, 2]
    assert set(seen) == {threading.current_thread().name}
