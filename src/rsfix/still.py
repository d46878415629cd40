"""Correcting one still image: scan -> motion (given, or from preview frames) -> plan -> zoom -> warp.

Both models go through :func:`correct_still`, the one way to correct a still: the global one
(:mod:`rsfix.rs`, the paper's; :func:`rsfix.rs.correct.frame_correction`, as in video) and the dense one
(:mod:`rsfix.dense`; :func:`rsfix.dense.correct.correct_frame` where the still is the preview's second frame,
as in video, else the preview's velocity field resampled).  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dense.correct import FlowJudgement, correct_dense_from_preview, dense_correction, fixed_zoom
from .dense.trajectories import check_both_sides
from .errors import InputError, NoReliableMotion
from .evaluate.quality import sharpness_kept
from .image.check import check_image
from .image.frame import RgbFrame
from .lens import focal_from_fov
from .motion.detector import MotionEstimate
from .options import CorrectionSettings
from .rs.correct import (
    Correction,
    FrameCorrection,
    check_size,
    frame_correction,
    frame_lens,
    rotation_field,
    velocity_from_preview,
)
from .rs.model import anchor_row
from .rs.rotation import FocalEstimate, RotationMotion, window_rotation
from .rs.scaler import Velocity
from .rs.scan import from_scan, to_scan
from .stabilize.framing import auto_zoom, zoom_matrix
from .timing import SensorTiming, TimingSpec

__all__ = ["Preview", "StillResult", "correct_still"]


@dataclass(frozen=True)
class Preview:
    """Two consecutive preview frames to measure motion on (the paper's capture mode).

    Attributes
    ----------
    prev, curr : ndarray
        Stored as the still is (same scan direction); they may be smaller than the still.
    readout_ms : float, optional
        Their readout time, if not the still's (default: the still's, spread over their rows).
    is_input : bool
        The still *is* ``curr`` (a frame corrected with the one before it).  The dense model then
        corrects the pair: ``prev``'s view fills what the frame's rows did not see, and
        ``trajectory="rigid"`` works.
    """

    prev: np.ndarray
    curr: np.ndarray
    readout_ms: float | None = None
    is_input: bool = False


@dataclass(frozen=True)
class StillResult:
    """What :func:`correct_still` did.

    Attributes
    ----------
    image : ndarray
        The corrected still, stored as the input was.
    timing : SensorTiming
        The (scan-oriented) still's timing.
    settings : CorrectionSettings
    zoom : float
        The zoom applied (``"auto"`` resolved).
    velocity : Velocity or None
        Global velocity in the still's grid (None: the dense model found no global vote).
    motion : MotionEstimate or None
        The preview frames' motion, when measured.
    correction : Correction or None
        The global model's plan (None with the dense model); with ``rotation``, the translation part of it.
    rotation : RotationMotion or None
        The global model's rotation field, where the preview frames showed a roll or a lens's growth of
        pan and tilt (:mod:`rsfix.rs.rotation`); the still was corrected with it.
    flow : FlowJudgement or None
        With the dense model or ``auto``: what was judged of the flow, and the model that corrected the still.
    sharpness_kept : float or None
        The corrected still's detail as a share of the input's (:func:`rsfix.evaluate.quality.sharpness_kept`;
        None where the input has none to measure).
    """

    image: np.ndarray
    timing: SensorTiming
    settings: CorrectionSettings
    zoom: float
    velocity: Velocity | None
    motion: MotionEstimate | None = None
    correction: Correction | None = None
    rotation: RotationMotion | None = None
    flow: FlowJudgement | None = None
    sharpness_kept: float | None = None

    def to_json(self) -> dict:
        """The ``rsfix correct --json`` document of a still."""
        s = self.settings
        if self.correction is not None:
            doc = self.correction.to_json()
            doc["affine"] = [[float(x) for x in row] for row in self.framed_affine()]
            if self.rotation is not None:  # the affine is then the translation's only
                doc["rotation"] = {"roll_deg_s": float(np.degrees(self.rotation.roll_rad_s)),
                                   "focal_px": self.rotation.focal_px}
        else:
            v = self.velocity
            doc = {"model": "dense" if self.flow is None else self.flow.model, "quality": s.quality,
                   "trajectory": s.trajectory, "trajectory_used": "constant" if self.flow is None else
                   self.flow.trajectory, "fov_deg": s.hfov_deg,
                   "tau_s": self.timing.row_time_s, "anchor_row": anchor_row(self.timing, s.anchor),
                   "global_velocity": None if v is None else [v.vx_px_s, v.vy_px_s]}
        doc["zoom"] = self.zoom
        doc["model_asked"] = s.model
        doc["sharpness_kept"] = None if self.sharpness_kept is None else round(self.sharpness_kept, 4)
        if self.flow is not None:
            doc.update(self.flow.to_json())
        if self.motion is not None:
            doc["motion"] = self.motion.to_json()
        return doc

    def covering_zoom(self) -> float | None:
        """The smallest zoom that hides the borders the global model's correction leaves undefined (None: the dense
        model)."""
        if self.correction is None:
            return None
        return auto_zoom([FrameCorrection(self.correction, self.rotation).source_points], self.timing.cols,
                         self.timing.rows)

    def framed_affine(self) -> np.ndarray:
        """The global model's affine with the zoom: output pixel -> input pixel (scan-oriented)."""
        return self.correction.affine @ zoom_matrix(self.zoom, self.timing.cols, self.timing.rows)


def _preview_velocity(preview: Preview, timing: SensorTiming, settings: CorrectionSettings, turn):
    """(velocity in the still's grid or None, motion, preview timing, turned prev, turned curr)."""
    prev, curr = turn(np.asarray(preview.prev)), turn(np.asarray(preview.curr))
    if prev.shape != curr.shape:
        def form(a):
            return f"{a.shape[1]}x{a.shape[0]}" + (f" with {a.shape[2]} channels" if a.ndim == 3 else " gray")
        raise InputError(f"preview frames differ ({form(prev)} and {form(curr)}): give two frames of the same stream")
    if timing.fps is None:
        raise InputError("preview frames need the frame rate (fps) to turn displacement into velocity")
    ph, pw = prev.shape[:2]
    pt = timing.rescaled(ph, pw) if preview.readout_ms is None else \
        SensorTiming.from_readout_ms(ph, pw, preview.readout_ms, fps=timing.fps)
    try:
        v, motion = velocity_from_preview(prev, curr, pt, (timing.cols, timing.rows),
                                          exact=settings.exact_scaler, motion=settings.motion)
    except NoReliableMotion:
        if not settings.model.uses_flow:
            raise
        v, motion = None, None  # the dense model does not need the global vote
    return v, motion, pt, prev, curr


def _dense(image, timing: SensorTiming, settings: CorrectionSettings, preview: Preview, velocity, parts,
           stored_width: int) -> tuple[np.ndarray, FlowJudgement | None]:
    pt, prev, curr = parts
    g = None if velocity is None else (velocity.vx_px_s, velocity.vy_px_s)
    if preview.is_input:
        # the focal length in pixels is the same for the stored and the turned image (square pixels)
        focal = None if settings.hfov_deg is None else focal_from_fov(stored_width, settings.hfov_deg)
        return dense_correction(image, [(prev, -1.0 / pt.fps)], timing.row_time_s,
                                anchor_row(timing, settings.anchor), settings, global_velocity=g, focal_px=focal)
    return correct_dense_from_preview(image, prev, curr, pt, timing, settings, global_velocity=g), None


def _check_request(settings: CorrectionSettings, velocity, preview: Preview | None) -> None:
    """Refuse settings that do not go with the motion given, or with a still, before any work."""
    if (velocity is None) == (preview is None):
        raise InputError("a still needs its motion: give preview frames or a velocity (not both)")
    if settings.model.uses_flow and preview is None:
        raise InputError("the dense model measures a velocity per pixel: give preview frames, not a velocity")
    check_both_sides(settings.trajectory, False)
    settings.check_fov_used()
    if settings.zoom == "dynamic":
        raise InputError("zoom 'dynamic' changes the zoom from frame to frame of a video: give a still 'auto' or a "
                         "factor")
    if settings.model.uses_flow:
        fixed_zoom(settings)  # refuses "auto" before any work


def _checked_images(image, preview: Preview | None) -> np.ndarray:
    """The still as an array (:func:`~rsfix.image.check.check_image`), once it and the preview frames are usable."""
    original = check_image(image, "image")
    if preview is not None:
        check_image(preview.prev, "preview.prev")
        check_image(preview.curr, "preview.curr")
        if preview.is_input and np.shape(preview.curr) != original.shape:
            raise InputError(f"preview.is_input says the still is preview.curr, but they differ in shape "
                             f"({np.shape(preview.curr)} and {original.shape}): give the still as curr, or "
                             "is_input=False")
    return original


def _resolved(timing, img: np.ndarray) -> SensorTiming:
    """The scan-oriented still's timing: a :class:`TimingSpec` resolved against its size, or a
    :class:`SensorTiming` for it."""
    if isinstance(timing, SensorTiming):
        check_size(img, timing)
        return timing
    if not isinstance(timing, TimingSpec):
        raise InputError(f"timing must be a TimingSpec (e.g. TimingSpec(readout_ms=20)) or a SensorTiming of the "
                         f"still, got {type(timing).__name__}")
    return timing.resolve(*img.shape[:2])


def correct_still(image: np.ndarray, timing: TimingSpec | SensorTiming,
                  settings: CorrectionSettings = CorrectionSettings(), *, velocity=None,
                  preview: Preview | None = None) -> StillResult:
    """Remove rolling-shutter distortion from a still, with a known ``velocity`` or from ``preview`` frames.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C)
        The still as stored (``settings.scan`` says how its rows were read).
    timing : TimingSpec or SensorTiming
        Resolved against the scan-oriented still's size (a SensorTiming: of that size).
    settings : CorrectionSettings
    velocity : Velocity or (vx, vy), optional
        Content velocity in px/s of the scan-oriented still's grid (global model only).
    preview : Preview, optional
        Frames to measure the motion on (the dense model needs them).

    Returns
    -------
    StillResult
        The corrected image (stored as the still was), the timing, velocity, motion and correction used.

    Raises
    ------
    InputError
        A bad image, preview frame or option (the message names it and the fix).
    TimingError
        Impossible timing (NaN, negative, a readout longer than the frame period).
    NoReliableMotion
        The global model and no reliable motion between the preview frames.
    """
    _check_request(settings, velocity, preview)
    turn, turn_back = to_scan(settings.scan), from_scan(settings.scan)
    original = _checked_images(image, preview)
    img = turn(original)
    t = _resolved(timing, img)
    motion = None
    if preview is not None:
        velocity, motion, *parts = _preview_velocity(preview, t, settings, turn)
    if settings.model.uses_flow:
        fixed, judged = _dense(img, t, settings, preview, velocity, parts, original.shape[1])
        fixed = turn_back(fixed)
        return StillResult(fixed, t, settings, float(settings.zoom), velocity, motion, flow=judged,
                           sharpness_kept=_kept(fixed, original))
    rotation = None if motion is None else _preview_rotation(motion, velocity, parts[0], t, settings,
                                                             original.shape[1])
    if rotation is not None:
        velocity = Velocity(*rotation.velocity_px_s)
    fix = frame_correction(velocity, t, anchor=settings.anchor, affine=settings.affine, rows=rotation)
    h, w = img.shape[:2]
    zoom = auto_zoom([fix.source_points], w, h) if settings.zoom == "auto" else float(settings.zoom)
    fixed = turn_back(fix.apply(RgbFrame(img, 0.0), None if zoom == 1.0 else zoom_matrix(zoom, w, h),
                                settings.warp).image)
    return StillResult(fixed, t, settings, zoom, fix.plan.velocity, motion, fix.plan, rotation,
                       sharpness_kept=_kept(fixed, original))


def _kept(fixed: np.ndarray, original: np.ndarray) -> float | None:
    """The corrected still's sharpness kept against its input (None: a flat input, nothing to measure)."""
    try:
        return sharpness_kept(fixed, original)
    except InputError:
        return None


def _preview_rotation(motion: MotionEstimate, velocity: Velocity, pt: SensorTiming, t: SensorTiming,
                      settings: CorrectionSettings, stored_width: int) -> RotationMotion | None:
    """The rotation field of the preview pair in the still's grid (:mod:`rsfix.rs.rotation`), or None where the
    translation model is as good (no roll, no lens growth worth a twentieth of a pixel)."""
    if settings.affine != "exact" or not settings.exact_scaler:
        return None  # the paper's model, as published
    sx, sy = t.cols / pt.cols, t.rows / pt.rows
    focal = None if settings.hfov_deg is None else focal_from_fov(stored_width, settings.hfov_deg) / sx
    lens = frame_lens(settings, pt)
    got = window_rotation(motion, 1.0 / t.fps, pt.row_time_s, (pt.cols, pt.rows), focal, lens)
    if got is None and lens is None:
        return None
    if got is not None and focal is None and lens is None:
        est = FocalEstimate(pt.cols)
        est.add(got[0], 1.0 / t.fps)
        focal = est.focal_px
    # the windows' vote holds where the field's median over them does: the field moves it to the centre
    v = np.array([velocity.vx_px_s / sx, velocity.vy_px_s / sy]) + (0.0 if got is None else got[1])
    roll = 0.0 if got is None else got[0].rotation[2]
    turn = rotation_field((v[0] * sx, v[1] * sy), roll, None if focal is None else focal * sx, t,
                          anchor_row(t, settings.anchor), frame_lens(settings, t), settings.undistort)
    return turn if turn.matters(t.cols, t.rows) else None
