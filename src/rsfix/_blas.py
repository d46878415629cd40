"""One BLAS thread while frames are corrected.

The per-frame fits (the sub-frame path, the rotation, the consensus) solve many small least-squares
problems; numpy hands them to OpenBLAS, whose threads spin while they wait for a core.  In the video
path the cores are already taken by the decoder, the encoder's threads and OpenCV's, and a 135 x 135
solve then took 65 ms instead of 0.15 ms: one thread is faster for every problem this size (measured in
``docs/log/design-notes.md`` 8.2.1).  :func:`one_blas_thread` limits BLAS (and only BLAS) to one thread for the
duration, through threadpoolctl, and restores the caller's setting afterwards.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

__all__ = ["one_blas_thread"]

_controller = None


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Within the block, the BLAS library numpy uses runs on one thread."""
    global _controller
    if _controller is None:
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController()  # finds the loaded BLAS once (about 2 ms)
    with _controller.limit(limits=1, user_api="blas"):
        yield
