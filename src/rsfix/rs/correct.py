"""The global model on one frame: velocity + timing -> model -> PTransform; the paper's capture mode.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, NoReliableMotion
from ..image.check import check_image
from ..image.sampling import warp_affine
from ..motion.detector import MotionEstimate, estimate_motion
from ..options import AFFINES, MotionOptions, WarpOptions, check_choice
from ..timing import SensorTiming
from ..stabilize.framing import zoom_matrix
from .model import RollingShutterModel, anchor_row as _anchor_row
from .scaler import Velocity, clamp_velocity, displacement_to_velocity

__all__ = ["Correction", "as_velocity", "check_plausible", "plan_correction", "apply_correction", "correct_image",
           "velocity_from_preview", "check_size"]


@dataclass(frozen=True)
class Correction:
    """Everything needed to correct one frame with the global model.

    Attributes
    ----------
    velocity : Velocity
        In pixels per second of the corrected image's grid (after clamping).
    row_time_s : float
    anchor_row : float
    affine : ndarray of shape (2, 3)
        Corrected pixel (x, y, 1) -> input pixel.
    affine_kind : str
        One of :data:`rsfix.options.AFFINES`.
    """

    velocity: Velocity
    row_time_s: float
    anchor_row: float
    affine: np.ndarray
    affine_kind: str = "exact"

    def to_json(self) -> dict:
        return {
            "velocity": [self.velocity.vx_px_s, self.velocity.vy_px_s],
            "clamped": bool(self.velocity.clamped),
            "tau_s": self.row_time_s,
            "anchor_row": self.anchor_row,
            "affine": [[float(v) for v in row] for row in self.affine],
            "model": "global",
            "affine_kind": self.affine_kind,
        }


def as_velocity(velocity) -> Velocity:
    """A :class:`Velocity` from a Velocity or a finite ``(vx, vy)`` pair in px/s."""
    if isinstance(velocity, Velocity):
        return velocity
    try:
        vx, vy = (float(v) for v in velocity)
    except (TypeError, ValueError):
        raise InputError(f"velocity must be a pair (vx, vy) in px/s, got {velocity!r}") from None
    if not (np.isfinite(vx) and np.isfinite(vy)):
        raise InputError(f"velocity must be finite, got ({vx}, {vy})")
    return Velocity(vx, vy)


#: The largest shift, in frame widths (x) or heights (y), the content may make during the readout.
MAX_SHIFT_FRAMES = 1.0
#: The largest vertical motion, in rows per row read (the corrected frame is then stretched 2x).
MAX_ROWS_PER_ROW = 0.5


def check_plausible(velocity: Velocity, timing: SensorTiming) -> None:
    """Refuse a velocity and timing whose correction would move rows by more than the frame."""
    dx = abs(velocity.vx_px_s) * timing.readout_s
    dy = abs(velocity.vy_px_s) * timing.row_time_s
    if dx > MAX_SHIFT_FRAMES * timing.cols or dy > MAX_ROWS_PER_ROW:
        raise InputError(
            f"velocity ({velocity.vx_px_s:.4g}, {velocity.vy_px_s:.4g}) px/s with a readout of "
            f"{timing.readout_s * 1e3:.4g} ms moves the content by ({dx:.4g} px, {dy * timing.rows:.4g} px) while the "
            f"{timing.cols}x{timing.rows} frame is read: more than the frame; check the velocity and the readout time")


def plan_correction(velocity, timing: SensorTiming, *, anchor: str | float = "middle",
                    affine: str = "exact") -> Correction:
    """Build the :class:`Correction` for a frame with ``timing``.

    Parameters
    ----------
    velocity : Velocity or (vx, vy)
        Content velocity in px/s of this frame's grid.
    timing : SensorTiming
        This frame's timing; with an effective area the velocity is clamped
        to the limits that keep the corrected area inside the sensor.
    anchor : {"middle", "top"} or float
    affine : {"exact", "paper"}
        ``"paper"`` uses the paper's first-order matrix (top anchor only).
    """
    check_choice(affine, AFFINES, "affine")
    if not isinstance(timing, SensorTiming):
        raise InputError(f"timing must be a SensorTiming (e.g. SensorTiming.from_readout_ms(rows, cols, ms)), "
                         f"got {type(timing).__name__}")
    v = as_velocity(velocity)
    check_plausible(v, timing)
    a = _anchor_row(timing, anchor)
    if timing.area is not None:
        v = clamp_velocity(v, timing, a)
    m = RollingShutterModel(v.vx_px_s, v.vy_px_s, timing.row_time_s, a)
    if affine == "paper":
        if a != 0.0:
            raise InputError("the paper's matrix is anchored at the top row: use anchor 'top' with affine 'paper'")
        rows = timing.area.height if timing.area is not None else timing.rows
        matrix = m.paper_affine(rows)
    else:
        matrix = m.affine()
    return Correction(v, timing.row_time_s, a, matrix, affine)


def apply_correction(image: np.ndarray, correction: Correction, warp: WarpOptions = WarpOptions(), *,
                     zoom: float = 1.0) -> np.ndarray:
    """Warp ``image`` with a planned correction (PTransform), zoomed by ``zoom`` about the centre."""
    matrix = correction.affine
    if zoom != 1.0:
        h, w = np.shape(image)[:2]
        matrix = matrix @ zoom_matrix(zoom, w, h)
    return warp_affine(image, matrix, interp=warp.interp, border=warp.border)


def check_size(image: np.ndarray, timing: SensorTiming) -> None:
    """Raise :class:`InputError` unless ``image`` has the size ``timing`` is for."""
    h, w = image.shape[:2]
    if (h, w) != (timing.rows, timing.cols):
        raise InputError(
            f"image is {w}x{h} but the timing is for a {timing.cols}x{timing.rows} frame: "
            "build the timing for this image's size"
        )


def correct_image(image: np.ndarray, *, velocity, timing: SensorTiming, anchor: str | float = "middle",
                  warp: WarpOptions = WarpOptions(), affine: str = "exact") -> np.ndarray:
    """Remove rolling-shutter distortion from one image with a known velocity.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C)
    velocity : Velocity or (vx, vy)
        Content velocity across the sensor in px/s of this image's grid.
    timing : SensorTiming
        Timing with ``rows == H`` and ``cols == W``.
    anchor : {"middle", "top"} or float
        Which row's read-out instant the result shows.
    warp : WarpOptions
    affine : {"exact", "paper"}

    Returns
    -------
    ndarray
        The corrected image, same shape and dtype.

    Examples
    --------
    >>> import numpy as np
    >>> from rsfix import SensorTiming
    >>> img = np.zeros((48, 64), np.uint8)
    >>> t = SensorTiming.from_readout_ms(48, 64, 30.0, fps=30)
    >>> correct_image(img, velocity=(100.0, 0.0), timing=t).shape
    (48, 64)
    """
    image = check_image(image)
    plan = plan_correction(velocity, timing, anchor=anchor, affine=affine)  # checks the timing too
    check_size(image, timing)
    return apply_correction(image, plan, warp)


def velocity_from_preview(prev: np.ndarray, curr: np.ndarray, preview_timing: SensorTiming,
                          capture_size: tuple[int, int] | None = None, *, exact: bool = True,
                          motion: MotionOptions = MotionOptions()) -> tuple[Velocity, MotionEstimate]:
    """Velocity in the capture grid from two preview frames (the paper's preview/capture mode).

    Parameters
    ----------
    prev, curr : ndarray
        Two consecutive preview frames.
    preview_timing : SensorTiming
        Timing of the preview frames (``fps`` required).
    capture_size : (width, height), optional
        Size of the image to be corrected; the velocity is scaled by the width
        and height ratios.  Default: the preview size.
    exact : bool
        Exact scaler (default) or the paper's ``v = D F``.
    motion : MotionOptions

    Raises
    ------
    NoReliableMotion
        When no window gave a reliable vector.
    """
    check_size(np.asarray(prev), preview_timing)
    est = estimate_motion(prev, curr, motion)
    if est.global_px is None:
        raise NoReliableMotion(f"no reliable motion between the preview frames: {est.reason}", est.reason,
                               param="preview")
    v = displacement_to_velocity(est.global_px, preview_timing, exact=exact)
    if capture_size is not None:
        sx = capture_size[0] / preview_timing.cols
        sy = capture_size[1] / preview_timing.rows
        v = Velocity(v.vx_px_s * sx, v.vy_px_s * sy)
    return v, est
