"""One OpenCV thread while a video is corrected with the dense model.

The dense model's video path already keeps more threads busy than a 2-core machine has cores: the correcting
thread, the flow thread and the backward flow's, the decoder's and x264's own.  OpenCV's parallel loops
(remap, filters, DIS) then only hand work to threads that wait for a core, and their hand-overs cost CPU: at
1080p one OpenCV thread took 20-60 ms less CPU a frame (``docs/dense.md``, "Speed at 1080p").
:func:`one_cv_thread` sets OpenCV's thread count to 1 for the duration and restores the caller's afterwards.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

__all__ = ["one_cv_thread"]


@contextmanager
def one_cv_thread() -> Iterator[None]:
    """Within the block, OpenCV runs its parallel loops on the calling thread (process-wide, as OpenCV's setting
    is); the caller's thread count comes back after it."""
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(before)
