"""The dense model on one frame: flows to its neighbours -> velocity field -> maps -> views.

The scaler and model of the global path, per pixel (:mod:`rsfix.dense.velocity`,
:mod:`rsfix.dense.maps`); :func:`correct_frame` is the model's one per-frame correction, from the measured
flows to a :class:`DenseCorrection` that samples and blends the views: stills and eval pairs give one
earlier neighbour (:func:`correct_dense`), video both (:mod:`rsfix.video.corrector`).  Conventions:
``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image.check import check_image, check_same
from ..image.frame import Frame, RgbFrame
from ..image.sampling import remap_image
from ..options import CorrectionSettings, Model, Trajectory, WarpOptions
from ..rs.model import anchor_row as _anchor_row
from ..stabilize.framing import zoom_grid, zoom_maps
from ..timing import SensorTiming
from .maps import DenseMaps, LazyMap, dense_maps, dense_source_map
from .settings import DenseSettings, dense_settings
from .trajectories import both_sides, check_both_sides
from .velocity import measure_flows, resample_velocity, velocity_field
from .views import combine_views

__all__ = ["DENSE", "FlowJudgement", "DenseCorrection", "correct_frame", "correct_dense", "dense_correction",
           "correct_dense_from_preview"]

#: The default settings of the dense model.
DENSE = CorrectionSettings(model="dense")


#: The smallest frame side the dense model's flow works on.
MIN_SIZE_PX = 32


def check_neighbours(image: np.ndarray, neighbours) -> list[float]:
    """The neighbours' ``dt_s`` if they are ``(image, dt_s)`` pairs of ``image``'s size and type, dt finite, not 0."""
    try:
        pairs = [(np.asarray(n), float(dt)) for n, dt in neighbours]
    except (TypeError, ValueError):
        raise InputError("neighbours must be (image, dt_s) pairs, dt_s < 0 for an earlier frame") from None
    if not pairs:
        raise InputError("the dense model needs at least one neighbouring frame: give (image, dt_s) pairs")
    for n, dt in pairs:
        check_same(image, n, ("image", "a neighbour"))
        if not np.isfinite(dt) or dt == 0:
            raise InputError(f"a neighbour's dt_s is {dt}: give its time from the frame in seconds, not 0")
    return [dt for _, dt in pairs]


def fixed_zoom(settings: CorrectionSettings) -> float:
    """The dense model's zoom: a fixed factor (``"auto"`` is the global model's)."""
    if settings.zoom == "auto":
        raise InputError("zoom 'auto' works with the global model; give the dense model a fixed zoom factor")
    return float(settings.zoom)


@dataclass(frozen=True)
class FlowJudgement:
    """What the dense model judged of a frame's flow (``--json``'s no-reference quality).

    Attributes
    ----------
    model : str
        ``global`` (one velocity corrected the frame: ``--model auto``) or ``dense``.
    unreliable_share : float
        The share of pixels whose flow failed the checks (forward-backward, a neighbour matching far worse).
    global_filled : float
        The share of pixels filled with the global velocity (no reliable pixel near); the other unreliable ones
        got the smooth velocity of their reliable surroundings.
    departing_share : float or None
        ``--model auto``: the share of pixels one velocity would have corrected differently
        (:func:`rsfix.dense.choice.fit_one_motion`).
    trajectory : str
        The trajectory that corrected the frame (``auto`` resolved: ``constant``, ``rigid``, ``accelerating``).
    """

    model: str
    unreliable_share: float
    global_filled: float
    departing_share: float | None = None
    trajectory: str = "constant"

    def to_json(self) -> dict:
        """``model_used``, ``trajectory_used``, ``flow_unreliable`` and how those pixels were ``filled``,
        ``one_motion_departing``."""
        r = round
        return {"model_used": self.model, "trajectory_used": self.trajectory,
                "flow_unreliable": r(self.unreliable_share, 4),
                "filled": {"surroundings": r(self.unreliable_share - self.global_filled, 4),
                           "global_velocity": r(self.global_filled, 4)},
                "one_motion_departing": None if self.departing_share is None else r(self.departing_share, 4)}


@dataclass(frozen=True)
class DenseCorrection:
    """One frame's correction by the dense model (:func:`correct_frame`): where each corrected pixel is sampled in
    the frame and in its neighbours (``maps``), and the views sampled and blended (:meth:`apply`).

    Attributes
    ----------
    maps : DenseMaps
    agreement_levels : float or None
        How the neighbours' views are blended in (:func:`rsfix.dense.views.combine_views`).
    phase_strength : float
        How much each blended view's weight falls with its sampling phase (:func:`rsfix.dense.views.phase_weight`).
    floor_levels : float
        Views that agree with the own one to within about this are hardly blended in
        (:func:`rsfix.dense.views.view_fractions`).
    """

    maps: DenseMaps
    agreement_levels: float | None
    phase_strength: float = 0.0
    floor_levels: float = 0.0

    @property
    def model(self) -> str:
        """``global`` where one velocity corrected the frame (``--model auto``: :attr:`DenseMaps.one_motion`), else
        ``dense``."""
        return "global" if self.maps.one_motion else "dense"

    @property
    def judgement(self) -> FlowJudgement:
        """What was judged of the frame's flow and how it was corrected."""
        m = self.maps
        return FlowJudgement(self.model, m.unreliable_share, m.global_filled,
                             None if m.fit is None else m.fit.departing_share, Trajectory(m.trajectory).value)

    @property
    def source_points(self):
        """Corrected pixel -> input pixel of the frame's own view, ``(x, y) -> (x', y')`` (full-grid pixels)."""
        return LazyMap(self.maps.grid, self.maps.work[0]).at

    def apply(self, frame: Frame, neighbours, framing=None, warp: WarpOptions = WarpOptions()) -> Frame:
        """``frame`` corrected, its neighbours' views (:class:`rsfix.image.frame.Frame` s, in the flows' order)
        blended in; ``framing`` the ``(x, y)`` grids of each output pixel in the corrected image
        (:func:`rsfix.stabilize.framing.zoom_grid`, :meth:`~rsfix.stabilize.framing.Framing.grid`; None: the same
        pixel).  Each map is made at full size when it is used."""
        def sample(f, x, y):
            if hasattr(f, "through"):  # a frame seen through a map of its own (rsfix.video.fused)
                f, (x, y) = f.frame, f.through(x, y)
            return f.warp_map(x, y, interp=warp.interp, border=warp.border)

        def fill(f, other, map_at, index, fraction):
            if hasattr(other, "through"):
                other, map_at = other.frame, other.through_at(map_at)
            return f.fill(other, map_at, index, fraction, interp=warp.interp, border=warp.border)

        return combine_views(frame, self.maps.lazy(framing), list(neighbours), self.agreement_levels, sample, fill,
                             phase_strength=self.phase_strength, floor_levels=self.floor_levels)


def correct_frame(flows, row_time_s: float, anchor_row: float, settings: DenseSettings, trajectory: str, *,
                  luma: np.ndarray | None = None, focal_px: float | None = None,
                  global_velocity=None) -> DenseCorrection:
    """The dense model's correction of one frame from its measured :class:`~rsfix.dense.velocity.NeighbourFlow` s.

    Parameters
    ----------
    flows : list of NeighbourFlow
        To each neighbour (:func:`rsfix.dense.velocity.measure_flows`).
    row_time_s, anchor_row : float
        tau and the anchor row a of the full grid.
    settings : DenseSettings
        With ``one_motion`` (``--model auto``), a frame that one velocity fits
        (:func:`rsfix.dense.choice.fit_one_motion`) is corrected with it as the global model corrects it: one
        affine map, the neighbours' views only filling what the frame did not see (:attr:`DenseCorrection.model`
        says ``global``).
    trajectory : str
        One of :data:`rsfix.options.TRAJECTORIES` (``auto`` and ``rigid+accelerating`` resolved for these flows).
    luma : ndarray, optional
        The frame's 8-bit luma (full size or working grid): the ``rigid`` trajectories need it (``auto`` too, for a
        frame with one neighbour).
    focal_px : float, optional
        With a ``rigid`` trajectory: the lens's focal length in pixels, if known.
    global_velocity : (vx, vy), optional
        Used where no pixel nearby has a reliable flow.
    """
    dm = dense_maps(flows, row_time_s, anchor_row, quality=settings, trajectory=trajectory, luma=luma,
                    focal_px=focal_px, global_velocity=global_velocity)
    if dm.one_motion:
        return DenseCorrection(dm, None)
    return DenseCorrection(dm, settings.agreement_levels, settings.phase_strength, settings.floor_levels)


def correct_dense(image: np.ndarray, neighbours, row_time_s: float, anchor_row: float,
                  settings: CorrectionSettings = DENSE, *, global_velocity=None,
                  focal_px: float | None = None) -> np.ndarray:
    """Correct ``image`` with a per-pixel velocity measured against its neighbours.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C)
    neighbours : sequence of (image, dt_s)
        Neighbouring frames, ``dt_s < 0`` for an earlier one, ``> 0`` for a later one.
    row_time_s, anchor_row : float
        tau and the anchor row a.
    settings : CorrectionSettings
        ``quality``, ``trajectory`` (``accelerating`` needs a neighbour before and one after; ``auto`` is
        ``accelerating`` where there are both, else ``constant``),
        ``warp`` and a fixed ``zoom`` are used; ``model`` ``auto`` corrects the frame with one velocity where one
        fits it (:attr:`rsfix.dense.settings.DenseSettings.one_motion`).
    global_velocity : (vx, vy), optional
        Used where no pixel nearby has a reliable flow.
    focal_px : float, optional
        With ``trajectory="rigid"``: the lens's focal length in pixels, if known
        (:func:`rsfix.lens.focal_from_fov`).

    Returns
    -------
    ndarray
        Same shape and dtype as ``image``.
    """
    return dense_correction(image, neighbours, row_time_s, anchor_row, settings, global_velocity=global_velocity,
                            focal_px=focal_px)[0]


def dense_correction(image: np.ndarray, neighbours, row_time_s: float, anchor_row: float,
                     settings: CorrectionSettings = DENSE, *, global_velocity=None,
                     focal_px: float | None = None) -> tuple[np.ndarray, FlowJudgement]:
    """:func:`correct_dense`'s image and what it judged of the flow (:attr:`DenseCorrection.judgement`)."""
    image = check_image(image, min_size=MIN_SIZE_PX)
    dts = check_neighbours(image, neighbours)
    s = dense_settings(settings.quality, one_motion=settings.model is Model.AUTO)
    check_both_sides(settings.trajectory, both_sides(dts))
    zoom = fixed_zoom(settings)
    flows = measure_flows(image, neighbours, s)
    frame = RgbFrame(image, 0.0)
    fix = correct_frame(flows, row_time_s, anchor_row, s, settings.trajectory, luma=frame.luma, focal_px=focal_px,
                        global_velocity=global_velocity)
    h, w = image.shape[:2]
    out = fix.apply(frame, [RgbFrame(n, dt) for n, dt in neighbours], zoom_grid(zoom, w, h) if zoom != 1.0 else None,
                    settings.warp).image
    return out, fix.judgement


def correct_dense_from_preview(image: np.ndarray, prev: np.ndarray, curr: np.ndarray, preview_timing: SensorTiming,
                               timing: SensorTiming, settings: CorrectionSettings = DENSE, *,
                               global_velocity=None) -> np.ndarray:
    """Capture mode with the dense model: the preview's velocity field, resampled to ``image``'s grid.

    For a frame corrected with the one before it (``image`` is ``curr``), use :func:`correct_dense`
    with ``prev`` as the neighbour: its view then fills what the frame's own rows did not see, and
    ``trajectory`` may be ``rigid``.

    Parameters
    ----------
    image : ndarray
        The capture to correct, with ``timing``.
    prev, curr : ndarray
        Two consecutive preview frames with ``preview_timing`` (``fps`` required).
    settings : CorrectionSettings
        ``trajectory`` must be ``auto`` or ``constant`` (the others need the frame the flow is measured on); model
        ``auto`` corrects per pixel here (the one-motion choice needs the frame the flow is measured on).
    global_velocity : (vx, vy), optional
        In the capture grid; used where no flow is reliable.
    """
    if preview_timing.fps is None:
        raise InputError("the preview frame rate is needed: give {fps} in the preview timing", param="fps")
    prev, curr = check_image(prev, "prev", min_size=MIN_SIZE_PX), check_image(curr, "curr", min_size=MIN_SIZE_PX)
    check_same(prev, curr, ("prev", "curr"))
    if settings.trajectory.needs_own_frame:
        raise InputError(f"trajectory {settings.trajectory!r} needs the frame the flow is measured on: correct "
                         "the second preview frame itself (the frame after PREV), or use a video")
    zoom = fixed_zoom(settings)
    sx, sy = preview_timing.cols / timing.cols, preview_timing.rows / timing.rows
    g = None if global_velocity is None else (global_velocity[0] * sx, global_velocity[1] * sy)
    vf = velocity_field(curr, [(prev, -1.0 / preview_timing.fps)], preview_timing.row_time_s,
                        quality=settings.quality, global_velocity=g)
    v = resample_velocity(vf.velocity, (timing.cols, timing.rows))
    a = _anchor_row(timing, settings.anchor)
    mx, my = dense_source_map(v, timing.row_time_s, a,
                              iterations=dense_settings(settings.quality).fixed_point_iterations)
    if zoom != 1.0:
        (mx, my), = zoom_maps([(mx, my)], zoom_grid(zoom, timing.cols, timing.rows))
    return remap_image(image, mx, my, interp=settings.warp.interp, border=settings.warp.border)
