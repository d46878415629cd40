"""The dense model on top of the gyro's rotation: what vision adds to a gyro.

A gyro states the camera's turn at every row's read instant; it does not see the camera move past a near scene,
nor things moving in it.  Each frame's rows are first turned to a smooth path ``S`` of the gyro's output
orientation (:meth:`GyroPlan.derotation`: the output's own path when stabilising, else that smoothed by
:data:`DEROTATE_SMOOTH_S`), so that the frames look taken by a camera turning smoothly along ``S``: the shake,
its jello and its skew are gone, and what is left moves slowly enough for the dense model's constant or
accelerating velocity.  The dense model (:mod:`rsfix.video.corrector`'s run, unchanged) then measures what is left
between these frames (the smooth turn, the translation, moving objects) and corrects each one's rows to its anchor
instant; its output shows the view of ``S`` there, turned last to the output's orientation at that instant (one
rotation through the lens, composed with the framing into the dense model's sampling grid).  The derotation is
composed with the dense model's maps too (:class:`DerotatedFrame`: only the flows are measured on a derotated
luma), so each frame is interpolated once.  A frame whose rows the gyro does not cover goes to the dense model as
it is; a frame alone in its shot is corrected along the gyro alone.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property

import cv2
import numpy as np

from ..options import CorrectedBy
from ..image.sampling import sample_points
from ..rs.oriented import GRID_STEP_PX, OrientedRows, oriented_rows
from ..rs.rotation import grid_maps
from ..timing import SensorTiming

__all__ = ["DEROTATE_SMOOTH_S", "DerotatedFrame", "FusedRun", "TurnedFraming"]

#: Without stabilisation, the frames are derotated to the gyro's orientation smoothed by a Gaussian of this many
#: seconds: shake above about 2 Hz is taken out by the gyro, the slower turn is left to the dense model.
DEROTATE_SMOOTH_S = 0.08


class DerotatedFrame:
    """A frame as the dense model sees it along the gyro: its luma turned to the path (the flows are measured on
    it), and sampled through its derotation ``maps`` (full-size ``(map_x, map_y)``): the dense model's maps are
    composed with them (:meth:`through`), so the frame itself is interpolated once."""

    def __init__(self, frame, maps: tuple[np.ndarray, np.ndarray]) -> None:
        self.frame, self.maps, self.time_s = frame, maps, frame.time_s

    @cached_property
    def luma(self) -> np.ndarray:
        return cv2.remap(self.frame.luma, *self.maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def through(self, map_x: np.ndarray, map_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the derotated frame's points ``(map_x, map_y)`` (full-size maps) lie in the frame."""
        return tuple(cv2.remap(m, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                     for m in self.maps)

    def through_at(self, map_at):
        """A map read at some output pixels (``map_at(x, y)``), continued into the frame."""
        def at(x, y):
            px, py = map_at(x, y)
            return tuple(sample_points(m, px, py, border="replicate") for m in self.maps)
        return at


class TurnedFraming:
    """A :class:`rsfix.stabilize.framing.Framing` whose :meth:`grid` also turns each output pixel from the output's
    orientation to the derotation path's, at the frame's anchor instant: where the dense model's corrected image
    (the path's view) holds the pixel.  ``times``: each frame index's first-row time, filled as frames come."""

    def __init__(self, base, gyro, path, timing: SensorTiming, anchor_row: float) -> None:
        self.base, self.gyro, self.path, self.timing, self.anchor = base, gyro, path, timing, anchor_row
        self.times: dict[int, float] = {}

    def matrix(self, index: int) -> np.ndarray:
        return self.base.matrix(index)

    def grid(self, index: int):
        t, time_s = self.timing, self.times.get(index)
        if time_s is None or not self.gyro.covers(time_s, t):
            return self.base.grid(index)
        at = time_s + self.anchor * t.row_time_s
        turn = self.path.rotations([at])[0].T @ self.gyro.output.rotations([at])[0]  # S(t_a)^T O(t_a)
        rows = OrientedRows(np.stack([turn, turn]), 0.0, self.gyro.optics(t))
        return grid_maps(rows.source_points, (t.rows, t.cols), (1, 1), self.base.matrix(index), GRID_STEP_PX)


class FusedRun:
    """Frames in, each derotated along the gyro (the ``framing``'s plan and path) and handed to the dense model's run
    (``dense``: a run built with ``write`` = this run's :meth:`written` and ``framing``), corrected frames out."""

    def __init__(self, write, framing: TurnedFraming, warp) -> None:
        self.write, self.framing, self.warp = write, framing, warp
        self.gyro, self.path, self.timing = framing.gyro, framing.path, framing.timing
        self.dense = None
        self.index = 0

    def written(self, frame, m) -> None:
        time_s = self.framing.times.pop(m.index, None)
        if isinstance(frame, DerotatedFrame):  # alone in its shot, so left as it was: along the gyro alone
            fix = self.gyro.correction(time_s, self.timing, self.framing.anchor)
            self.write(fix.apply(frame.frame, self.framing.matrix(m.index), self.warp),
                       replace(m, corrected_by=CorrectedBy.GYRO))
            return
        fused = time_s is not None and self.gyro.covers(time_s, self.timing)
        self.write(frame, replace(m, corrected_by=CorrectedBy.GYRO_DENSE) if fused else m)

    def push(self, f) -> None:
        k, self.index = self.index, self.index + 1
        t = self.timing
        self.framing.times[k] = f.time_s
        if self.gyro.covers(f.time_s, t):
            rows = oriented_rows(self.gyro.orientation, f.time_s, t.row_time_s, t.rows, self.path, self.gyro.optics(t))
            f = DerotatedFrame(f, rows.plane_maps((t.rows, t.cols)))
        self.dense.push(f)

    def finish(self) -> None:
        self.dense.finish()

    def close(self) -> None:
        self.dense.close()
