"""Decoding, correcting and encoding overlapped: the decoder and the encoder each run in a thread of their
own, joined to the correcting thread by bounded queues (memory stays flat: at most :data:`DEPTH` frames
wait at each end).

PyAV's codecs and OpenCV release the GIL while they work, so the encoder's wait for its own threads
no longer holds up the next frame's motion and warp.  Everything that touches the output container
(frames, copied packets, closing) goes through the one writer thread, in order; everything that
touches the input, through the decoder's.  An error in either thread is raised in the caller's at
its next call.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Iterator

__all__ = ["DEPTH", "depth_for", "prefetch", "BackgroundWriter"]

#: Frames that may wait between two stages.
DEPTH = 4
#: Frames larger than this (pixels) wait two at a time (a 4K frame is 12 MB, and the encoder's lookahead
#: alone takes 1.5 GB there).
LARGE_FRAME_PX = 4_000_000


def depth_for(width: int, height: int) -> int:
    """How many frames may wait between two stages, for frames of this size."""
    return 2 if width * height > LARGE_FRAME_PX else DEPTH


_END = object()


def _put(q: queue.Queue, item, stop: threading.Event) -> bool:
    """Put ``item`` unless ``stop`` is set first; whether it was put."""
    while not stop.is_set():
        try:
            q.put(item, timeout=0.1)
            return True
        except queue.Full:
            continue
    return False


def prefetch(items: Iterator, depth: int = DEPTH) -> Iterator:
    """``items`` produced by a background thread, ``depth`` ahead of the consumer."""
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def produce() -> None:
        try:
            for item in items:
                if not _put(q, (True, item), stop):
                    return
            _put(q, (True, _END), stop)
        except BaseException as e:  # handed to the consumer
            _put(q, (False, e), stop)
        finally:
            # closed here, in its own thread: a prefetch inside ``items`` (the dense model's flows read the
            # decoder's) then stops and joins its thread before this one ends, so no thread outlives the call
            close = getattr(items, "close", None)
            if close is not None:
                close()

    t = threading.Thread(target=produce, name="rsfix-decode", daemon=True)
    try:
        t.start()  # inside: a signal right after the start still stops and joins the thread
        while True:
            ok, item = q.get()
            if not ok:
                raise item
            if item is _END:
                return
            yield item
    finally:
        stop.set()
        _join(t)


def _join(t: threading.Thread) -> None:
    """Join ``t`` if it was started, also when a signal cut its start short (it is then starting: wait)."""
    while t.ident is not None:
        try:
            t.join()
            return
        except RuntimeError:  # started, but not yet marked so
            time.sleep(0.01)


class BackgroundWriter:
    """A writer (``write``, ``copy_packet``, ``close(ok)``, attributes) whose work runs in a thread of its own."""

    def __init__(self, writer, depth: int = DEPTH) -> None:
        self.writer = writer
        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="rsfix-encode", daemon=True)
        self._thread.start()

    def __getattr__(self, name):  # padded, skipped, pix_fmt, ... of the writer
        return getattr(self.writer, name)

    def _run(self) -> None:
        while True:
            kind, item = self._q.get()
            if kind == "end":
                return
            if self._error is not None:
                continue  # drain after an error
            try:
                (self.writer.write if kind == "frame" else self.writer.copy_packet)(item)
            except BaseException as e:
                self._error = e
                self._stop.set()

    def _raise(self) -> None:
        if self._error is not None:
            raise self._error

    def write(self, frame) -> None:
        self._raise()
        _put(self._q, ("frame", frame), self._stop)
        self._raise()

    def copy_packet(self, packet) -> None:
        _put(self._q, ("packet", packet), self._stop)

    def close(self, ok: bool = True) -> None:
        """Wait for the queued work, then close the writer (``ok=False``: drop what is queued); once."""
        if self._closed:
            return
        self._closed = True
        if not ok:
            self._stop.set()
            while True:  # drop what waits, so the thread sees the end at once
                try:
                    self._q.get_nowait()
                except queue.Empty:
                    break
        self._q.put(("end", None))
        self._thread.join()
        self.writer.close(ok=ok and self._error is None)
        if ok:
            self._raise()
