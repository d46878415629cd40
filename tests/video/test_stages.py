"""The decoder and encoder threads (video/stages.py): order, errors and stopping."""

import threading

import pytest

from rsfix.video.stages import BackgroundWriter, prefetch


def test_prefetch_keeps_order_and_raises_the_producers_error():
    assert list(prefetch(iter(range(50)), depth=3)) == list(range(50))

    def broken():
        yield 1
        raise ValueError("corrupt after 1 frame")

    got = []
    with pytest.raises(ValueError, match="corrupt"):
        for x in prefetch(broken()):
            got.append(x)
    assert got == [1]


def test_prefetch_stops_its_thread_when_the_consumer_stops():
    made = []

    def endless():
        i = 0
        while True:
            made.append(i)
            yield i
            i += 1

    gen = prefetch(endless(), depth=2)
    assert [next(gen) for _ in range(5)] == [0, 1, 2, 3, 4]
    assert any(t.name == "rsfix-decode" for t in threading.enumerate())
    gen.close()
    assert not any(t.name == "rsfix-decode" for t in threading.enumerate())  # joined, not left running
    assert len(made) <= 5 + 2 + 1  # no more than the queue's depth ahead


class Recorder:
    def __init__(self, fail_at=None):
        self.log, self.fail_at, self.closed = [], fail_at, None
        self.padded = True

    def write(self, frame):
        if frame == self.fail_at:
            raise OSError("disk full")
        self.log.append(("frame", frame))

    def copy_packet(self, packet):
        self.log.append(("packet", packet))

    def close(self, ok=True):
        self.closed = ok


def test_background_writer_keeps_frames_and_packets_in_order():
    r = Recorder()
    w = BackgroundWriter(r, depth=2)
    for i in range(20):
        w.write(i)
        if i % 5 == 0:
            w.copy_packet(f"audio{i}")
    w.close(ok=True)
    assert r.closed is True and w.padded is True
    assert [x for k, x in r.log if k == "frame"] == list(range(20))
    assert r.log.index(("packet", "audio5")) == r.log.index(("frame", 5)) + 1


def test_background_writer_raises_the_encoders_error_and_closes_as_failed():
    r = Recorder(fail_at=3)
    w = BackgroundWriter(r, depth=2)
    with pytest.raises(OSError, match="disk full"):
        for i in range(100):
            w.write(i)
        w.close(ok=True)
    w.close(ok=False)
    assert r.closed is False and len(r.log) == 3


def test_background_writer_dropped_on_failure():
    r = Recorder()
    w = BackgroundWriter(r)
    w.write(1)
    w.close(ok=False)
    assert r.closed is False
