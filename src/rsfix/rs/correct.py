"""The global model on one frame: velocity + timing -> model -> the frame's correction -> warp; capture mode.

:func:`frame_correction` is the global model's one per-frame correction (a :class:`FrameCorrection`: the
translation's affine, or a map of rows such as the rotation field, and its warp); :func:`rsfix.still.correct_still`
and the video's :class:`~rsfix.video.corrector.Corrector` both apply it.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, NoReliableMotion
from ..image.check import check_image
from ..image.frame import Frame, RgbFrame
from ..lens import Lens
from ..motion.detector import MotionEstimate, estimate_motion
from ..options import (
    AFFINES,
    CorrectionSettings,
    MotionOptions,
    WarpOptions,
    check_choice,
)
from ..stabilize.framing import zoom_matrix
from ..timing import SensorTiming
from .model import RollingShutterModel
from .model import anchor_row as _anchor_row
from .rotation import RotationMotion
from .scaler import Velocity, clamp_velocity, displacement_to_velocity

__all__ = ["Correction", "FrameCorrection", "frame_correction", "rotation_field", "frame_lens", "as_velocity",
           "check_plausible", "velocity_from_preview", "check_size",
           "plan_correction", "apply_correction", "correct_image"]  # the last three: deprecated


@dataclass(frozen=True)
class Correction:
    """The global model's translation of one frame: its velocity, timing and affine (:func:`frame_correction`).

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


def _plan(velocity, timing: SensorTiming, anchor: str | float, affine: str) -> Correction:
    """The translation's :class:`Correction` (:func:`frame_correction`)."""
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


@dataclass(frozen=True)
class FrameCorrection:
    """One frame's correction by the global model: where each corrected pixel is sampled (:attr:`source_points`)
    and the warp that samples it (:meth:`apply`).

    Attributes
    ----------
    plan : Correction or None
        The translation's plan; its affine corrects the frame where ``rows`` is None (None: not planned, the
        rows correct the frame).
    rows : RotationMotion, RowMap or None
        A map that corrects the frame instead of the affine: the rotation field (:mod:`rsfix.rs.rotation`), an
        accelerating path (:func:`rsfix.rs.model.accelerating_row_map`), anything with ``source_points`` and
        ``plane_maps``.
    """

    plan: Correction | None
    rows: object = None

    @property
    def source_points(self):
        """Corrected pixel -> input pixel: the affine (2 x 3) where it corrects the frame, else the rows' function
        ``(x, y) -> (x', y')`` (what :func:`rsfix.stabilize.framing.auto_zoom` takes)."""
        return self.plan.affine if self.rows is None else self.rows.source_points

    def apply(self, frame: Frame, framing: np.ndarray | None = None, warp: WarpOptions = WarpOptions()) -> Frame:
        """``frame`` (:class:`rsfix.image.frame.Frame`, every plane) corrected, ``framing`` (3 x 3: output pixel ->
        corrected image, a zoom and stabilising motion; None: none) applied first."""
        if self.rows is not None:
            return frame.warp_rows(self.rows, framing, interp=warp.interp, border=warp.border)
        affine = self.plan.affine if framing is None else self.plan.affine @ framing
        return frame.warp(affine, interp=warp.interp, border=warp.border)


def frame_correction(velocity, timing: SensorTiming, *, anchor: str | float = "middle", affine: str = "exact",
                     rows=None) -> FrameCorrection:
    """The global model's correction of one frame with ``timing``.

    Parameters
    ----------
    velocity : Velocity or (vx, vy) or None
        Content velocity in px/s of this frame's grid (None with ``rows``: nothing to plan).
    timing : SensorTiming
        This frame's timing; with an effective area the velocity is clamped
        to the limits that keep the corrected area inside the sensor.
    anchor : {"middle", "top"} or float
    affine : {"exact", "paper"}
        ``"paper"`` uses the paper's first-order matrix (top anchor only).
    rows : RotationMotion or RowMap, optional
        The map that corrects the frame instead of the translation's affine (:class:`FrameCorrection`).

    Examples
    --------
    >>> import numpy as np
    >>> from rsfix import SensorTiming
    >>> from rsfix.image.frame import RgbFrame
    >>> t = SensorTiming.from_readout_ms(48, 64, 30.0, fps=30)
    >>> fix = frame_correction((100.0, 0.0), t)
    >>> fix.apply(RgbFrame(np.zeros((48, 64), np.uint8), 0.0)).image.shape
    (48, 64)
    """
    check_choice(affine, AFFINES, "affine")
    if not isinstance(timing, SensorTiming):
        raise InputError(f"timing must be a SensorTiming (e.g. SensorTiming.from_readout_ms(rows, cols, ms)), "
                         f"got {type(timing).__name__}")
    if velocity is None:
        if rows is None:
            raise InputError("a frame's correction needs its velocity (vx, vy) in px/s, or the rows that correct it")
        return FrameCorrection(None, rows)
    return FrameCorrection(_plan(velocity, timing, anchor, affine), rows)


def frame_lens(settings: CorrectionSettings, timing: SensorTiming) -> Lens | None:
    """The settings' lens for frames of ``timing``'s size (None: no lens)."""
    return None if settings.lens is None else settings.lens.scaled(timing.cols, timing.rows)


def rotation_field(velocity_px_s, roll_rad_s: float, focal_px: float | None, timing: SensorTiming,
                   anchor_row: float, lens: Lens | None = None, rectilinear: bool = False) -> RotationMotion:
    """A frame's rotation field (:class:`~rsfix.rs.rotation.RotationMotion`): with a ``lens`` (:func:`frame_lens`)
    about its principal point with its ``fx`` (``focal_px`` unused), else about the frame's centre with
    ``focal_px`` (None: uniform pan and tilt); ``rectilinear`` (``settings.undistort``): the pinhole's output."""
    centre = ((timing.cols - 1) / 2.0, (timing.rows - 1) / 2.0) if lens is None else (lens.cx, lens.cy)
    return RotationMotion(velocity_px_s, roll_rad_s, focal_px if lens is None else lens.fx, timing.row_time_s,
                          anchor_row, centre, lens, rectilinear)


def check_size(image: np.ndarray, timing: SensorTiming) -> None:
    """Raise :class:`InputError` unless ``image`` has the size ``timing`` is for."""
    h, w = image.shape[:2]
    if (h, w) != (timing.rows, timing.cols):
        raise InputError(
            f"image is {w}x{h} but the timing is for a {timing.cols}x{timing.rows} frame: "
            "build the timing for this image's size"
        )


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


def _deprecated(name: str, instead: str) -> None:
    warnings.warn(f"rsfix.{name} is deprecated and goes in the next release: correct a still with rsfix.correct_still"
                  f"{instead}", DeprecationWarning, stacklevel=3)


def plan_correction(velocity, timing: SensorTiming, *, anchor: str | float = "middle",
                    affine: str = "exact") -> Correction:
    """Deprecated: :func:`rsfix.still.correct_still` corrects a still; one frame's plan is
    ``frame_correction(velocity, timing, anchor=..., affine=...).plan``."""
    _deprecated("plan_correction", ", one frame's plan with rsfix.rs.correct.frame_correction(...).plan")
    return frame_correction(velocity, timing, anchor=anchor, affine=affine).plan


def apply_correction(image: np.ndarray, correction: Correction, warp: WarpOptions = WarpOptions(), *,
                     zoom: float = 1.0) -> np.ndarray:
    """Deprecated: :func:`rsfix.still.correct_still` corrects a still; one frame's warp is
    :meth:`FrameCorrection.apply`."""
    _deprecated("apply_correction", ", one frame with rsfix.rs.correct.frame_correction(...).apply")
    h, w = np.shape(image)[:2]
    framing = None if zoom == 1.0 else zoom_matrix(zoom, w, h)
    return FrameCorrection(correction).apply(RgbFrame(image, 0.0), framing, warp).image


def correct_image(image: np.ndarray, *, velocity, timing: SensorTiming, anchor: str | float = "middle",
                  warp: WarpOptions = WarpOptions(), affine: str = "exact") -> np.ndarray:
    """Deprecated: ``correct_still(image, timing, CorrectionSettings(anchor=..., warp=..., affine=...),
    velocity=velocity).image`` (:func:`rsfix.still.correct_still`) is the same correction."""
    _deprecated("correct_image", "(image, timing, CorrectionSettings(anchor=, warp=, affine=), velocity=).image")
    image = check_image(image)
    fix = frame_correction(velocity, timing, anchor=anchor, affine=affine)  # checks the timing too
    check_size(image, timing)
    return fix.apply(RgbFrame(image, 0.0), None, warp).image
