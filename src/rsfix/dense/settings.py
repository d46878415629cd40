"""Settings of the dense model: how flow is measured and checked, behind the ``quality`` names."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2

from ..errors import InputError
from ..options import Quality, Vocabulary, check_choice

__all__ = ["FlowSettings", "DenseSettings", "QUALITY", "dense_settings", "MIN_WORKING_WIDTH", "WorkingFilter",
           "WORKING_FILTERS"]

#: The narrowest working resolution (:mod:`rsfix.dense.working`).
MIN_WORKING_WIDTH = 64


class WorkingFilter(Vocabulary):
    """How a frame is reduced to its working grid (:mod:`rsfix.dense.working`): ``cv2.pyrDown``, or block means."""

    GAUSSIAN = "gaussian"
    AREA = "area"


WORKING_FILTERS = WorkingFilter.words()


@dataclass(frozen=True)
class FlowSettings:
    """How a flow is measured (:mod:`rsfix.dense.flow`).

    Attributes
    ----------
    preset : int
        ``cv2.DISOPTICAL_FLOW_PRESET_*``.
    finest_scale : int or None
        DIS finest pyramid level (0 = full resolution); None keeps the preset's.
    prealign : bool
        Measure DIS after a homography pre-alignment (where one is fitted).
    fuse : bool
        With ``prealign``, also measure DIS without it and take, per pixel, the candidate that matches best.
    fusion_window_px : int
        Side of the box over which the two candidates' matching errors are compared.
    warm_start : bool
        Video: DIS starts from the previous pair's flows (in the same shot), which bring it the large
        displacements the pre-alignment is for: the pre-aligned candidate is then not measured.
    coarse_start_px : float or None
        Without ``prealign`` and with no flow to start from: DIS starts from the coarse stage's translation
        (:func:`rsfix.motion.coarse.coarse_displacement`, a phase correlation of small copies) where it moves
        more than this many pixels (large motion, which DIS's pyramid alone loses); None: never.
    """

    preset: int = cv2.DISOPTICAL_FLOW_PRESET_MEDIUM
    finest_scale: int | None = None
    prealign: bool = False
    fuse: bool = True
    fusion_window_px: int = 31
    warm_start: bool = True
    coarse_start_px: float | None = 8.0


@dataclass(frozen=True)
class DenseSettings:
    """Flow, reliability and synthesis settings behind a ``quality`` name (the presets: :data:`QUALITY`; the
    names: :class:`rsfix.options.Quality`).

    Attributes
    ----------
    flow : FlowSettings
        How each flow is measured.
    check_consistency : bool
        Forward-backward check and fill of unreliable pixels (doubles the flow cost).
    fb_tolerance_px, fb_tolerance_rel : float
        A pixel is unreliable when its forward-backward error exceeds
        ``fb_tolerance_px + fb_tolerance_rel * |flow|``.
    fill_sigma_px : float
        Gaussian sigma of the smooth velocity that replaces unreliable pixels.
    fixed_point_iterations : int
    agreement_levels : float or None
        Combine each corrected pixel with the neighbours' views of the same scene point, each weighted
        ``exp(-(d / agreement_levels)**2)`` against the frame's own view (weight 1), d the luma difference
        in 8-bit levels; None uses a neighbour only where the frame itself did not see the point.
    phase_strength : float
        With ``agreement_levels``: each view's weight is multiplied by its :func:`rsfix.dense.views.phase_weight`
        of this strength (0: not), so the less interpolated of two views that agree counts more.
    floor_levels : float
        With ``agreement_levels``: a neighbour's weight is also multiplied by ``1 - exp(-(d / floor_levels)**2)``:
        a view within about this many levels of the frame's own is hardly blended in (0: not;
        :func:`rsfix.dense.views.view_fractions`).
    working_width : int or None
        Measure flow, velocity and trajectories on the frame halved until it is at most this wide
        (:mod:`rsfix.dense.working`); None: at full resolution.
    min_working_width : int or None
        A frame no wider than ``working_width`` is still halved once where its half is at least this wide.
    working_filter : WorkingFilter
        How the frame is reduced to the working grid: ``"gaussian"`` (``cv2.pyrDown``) or ``"area"`` (block
        means: sharper, which DIS's medium preset measures better; :mod:`rsfix.dense.working`).
    one_motion : bool
        ``--model auto``: a frame that one velocity fits (:func:`rsfix.dense.choice.fit_one_motion`) is corrected
        with it, as the global model corrects (one affine map; the neighbours' views only fill what the frame did
        not see).
    mismatch_ratio, mismatch_levels : float or None, float
        With two or more neighbours (in video, one on each side): a pixel's flow to one of them is not used
        where its matching error (:func:`rsfix.dense.flow.matching_error`, a 5-pixel box on the working grid)
        exceeds ``mismatch_ratio`` times the best one's plus ``mismatch_levels`` (8-bit levels): an occlusion or
        a flow that failed on one side; None: every flow always used.
    """

    flow: FlowSettings = field(default_factory=FlowSettings)
    check_consistency: bool = False
    fb_tolerance_px: float = 2.0
    fb_tolerance_rel: float = 0.2
    fill_sigma_px: float = 8.0
    fixed_point_iterations: int = 5
    agreement_levels: float | None = None
    phase_strength: float = 0.0
    floor_levels: float = 0.0
    working_width: int | None = None
    min_working_width: int | None = None
    working_filter: WorkingFilter = WorkingFilter.GAUSSIAN
    mismatch_ratio: float | None = 2.0
    mismatch_levels: float = 12.0
    one_motion: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "working_filter", check_choice(self.working_filter, WorkingFilter, "working filter"))
        if self.working_width is not None and (isinstance(self.working_width, bool) or
                                               int(self.working_width) != self.working_width or
                                               self.working_width < MIN_WORKING_WIDTH):
            raise InputError(f"working_width {self.working_width!r}: give a whole number of pixels of at least "
                             f"{MIN_WORKING_WIDTH}, or None for full resolution")


#: How much a blended view's weight falls with its sampling phase in ``balanced`` and ``best``
#: (:func:`rsfix.dense.views.phase_weight`; measurements: ``docs/sharpness.md``).
PHASE_STRENGTH = 0.8
#: Within about this many 8-bit levels of the frame's own view a neighbour's is hardly blended in, in ``balanced``
#: and ``best`` (:func:`rsfix.dense.views.view_fractions`): 0, not used.  5 kept 0.006-0.017 more of the pairs'
#: detail and 0.02-0.07 dB, but cost 0.18 dB on exact frames (it keeps the own view where the phase weight would
#: take the sharper one) and 1.1 dB with sensor noise (``docs/sharpness.md``).
FLOOR_LEVELS = 0.0

#: The presets behind each :class:`rsfix.options.Quality` (measurements: ``docs/log/design-notes.md``,
#: ``docs/dense-speed.md``).  ``best``'s forward-backward tolerance is lenient on purpose: it only catches
#: flow that failed outright; ``best`` measures at full resolution.
QUALITY = dict(zip(Quality, (
    DenseSettings(FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_FAST), working_width=640, min_working_width=320),
    DenseSettings(FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM, prealign=True, fuse=False), agreement_levels=20.0,
                  phase_strength=PHASE_STRENGTH, floor_levels=FLOOR_LEVELS, working_width=640, working_filter="area"),
    DenseSettings(FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM, finest_scale=0, prealign=True, fuse=False,
                                warm_start=False),
                  check_consistency=True, fb_tolerance_px=16.0, fb_tolerance_rel=1.0, agreement_levels=20.0,
                  phase_strength=PHASE_STRENGTH, floor_levels=FLOOR_LEVELS),
)))


def dense_settings(quality, *, one_motion: bool | None = None) -> DenseSettings:
    """The :class:`DenseSettings` for a quality name (a DenseSettings passes through), with ``one_motion`` if
    given (``--model auto``)."""
    s = quality if isinstance(quality, DenseSettings) else QUALITY[check_choice(quality, Quality, "quality")]
    return s if one_motion is None or one_motion == s.one_motion else replace(s, one_motion=one_motion)
