"""The progress bar of long work: ``frames, fps, ETA`` on one stderr line."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """A :data:`rsfix.video.pipeline.Progress` callback drawing one stderr line, at most 4 times a second."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.stage = None
        self.start = self.last = 0.0

    def __call__(self, stage: str, done: int, total: int | None) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if stage != self.stage:
            self.close()
            self.stage, self.start, self.last = stage, now, 0.0
        if now - self.last < 0.25 and (total is None or done < total):
            return
        self.last = now
        el = now - self.start
        fps = done / el if el > 0 else 0.0
        if total:
            eta = (total - done) / fps if fps > 0 else 0.0
            bar = "#" * int(24 * done / total)
            msg = f"\r{stage} [{bar:24s}] {done}/{total} frames  {fps:5.1f} fps  ETA {eta:4.0f} s"
        else:
            msg = f"\r{stage} {done} frames  {fps:5.1f} fps"
        sys.stderr.write(msg)
        sys.stderr.flush()

    def close(self) -> None:
        """End the current line."""
        if self.enabled and self.stage is not None:
            sys.stderr.write("\n")
            sys.stderr.flush()
        self.stage = None
