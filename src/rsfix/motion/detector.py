"""Motion detection: luma -> (coarse stage) -> template windows -> Lucas-Kanade -> agreement -> PMVselect.

``method="lk"`` (default): the coarse stage (:mod:`rsfix.motion.coarse`) finds the dominant
translation on a small copy, the 16 windows refine it from there to sub-pixel, their vectors are
grouped by agreement (:mod:`rsfix.motion.consensus`) and PMVselect votes within the chosen group
(among its windows that also pass the paper's residual test, when at least three do).  Where too few windows
are textured to vote, the whole frame's translation (:mod:`rsfix.motion.whole`) stands in.
``method="paper"``: the paper's detector as published (windows searched around zero or a given
``initial``, each valid by its own texture and residual, PMVselect over the valid ones).
``method="exhaustive"``: the paper's SSD baseline.

Convention (``docs/conventions.md``): content at (x, y) in ``prev`` is at
(x + dx, y + dy) in ``curr``; x to the right, y down, in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..image.check import check_image
from ..image.luma import luma_255, luma_u8
from ..image.pyramid import Pyramid
from ..options import MIN_GROUP, MotionOptions
from .coarse import coarse_displacement
from .consensus import choose_group, group_windows
from .exhaustive import exhaustive_search
from .lk import track_windows
from .pmvselect import pmv_select
from .whole import whole_frame_translation
from .windows import WindowLayout, layout_windows

__all__ = ["MotionEstimate", "estimate_motion"]


@dataclass(frozen=True)
class MotionEstimate:
    """Result of :func:`estimate_motion`.

    Attributes
    ----------
    global_px : ndarray of shape (2,) or None
        Global displacement ``(dx, dy)`` in pixels per frame; ``None`` when no
        window gave a reliable vector (see ``reason``).
    local_px : ndarray of shape (K, 2)
        One vector per window.
    valid : ndarray of shape (K,), bool
        The windows that voted for ``global_px``; ``method="lk"``: the chosen group (its vote is ``voted``), with
        the smooth windows that agree with it (they join the group, not its vote).
    windows : ndarray of shape (K, 4), int
        ``(x, y, w, h)`` of each template window in ``prev``.
    method : str
    reason : str
        Why ``global_px`` is ``None`` (empty otherwise).
    group : ndarray of shape (K,), int
        ``method="lk"``: each window's agreement group (0 the largest, -1 none); the valid
        windows are one group.  Otherwise 0 for valid windows and -1 for the rest.
    coarse_px : (dx, dy) or None
        The coarse stage's displacement, the windows' start (``method="lk"`` without ``initial``); None
        where the frames did not match (:data:`rsfix.motion.coarse.MIN_RESPONSE`: flat or unrelated frames).
    voted : ndarray of shape (K,), bool, or None
        ``method="lk"``: the windows PMVselect's median was taken over.
    tracked : ndarray of shape (K,), bool, or None
        ``method="lk"``: the windows tracked at all (textured, followed, still inside the frame); the others
        of them agree with no group of windows, or with another group than the chosen one.
    whole_frame : bool
        ``global_px`` is the whole frame's translation (:mod:`rsfix.motion.whole`): fewer than
        :data:`~rsfix.options.MIN_GROUP` windows were textured enough to vote (none is ``valid``).
    """

    global_px: np.ndarray | None
    local_px: np.ndarray
    valid: np.ndarray
    windows: np.ndarray
    method: str
    reason: str = ""
    group: np.ndarray | None = None
    coarse_px: tuple[float, float] | None = None
    voted: np.ndarray | None = None
    tracked: np.ndarray | None = None
    whole_frame: bool = False

    def scaled(self, factor: float) -> "MotionEstimate":
        """The same estimate in the pixels of a frame ``factor`` times as large (from a reduced copy)."""
        return replace(self, global_px=None if self.global_px is None else self.global_px * factor,
                       local_px=self.local_px * factor, windows=np.round(self.windows * factor).astype(int),
                       coarse_px=None if self.coarse_px is None else (self.coarse_px[0] * factor,
                                                                      self.coarse_px[1] * factor))

    def to_json(self) -> dict:
        """The ``rsfix motion --json`` document."""
        return {
            "global": None if self.global_px is None else [float(v) for v in self.global_px],
            "local": [[float(a), float(b)] for a, b in self.local_px],
            "valid": [bool(v) for v in self.valid],
            "windows": [[int(v) for v in w] for w in self.windows],
            "group": [int(g) for g in (np.where(self.valid, 0, -1) if self.group is None else self.group)],
            "method": self.method,
            "whole_frame": self.whole_frame,
        }


def estimate_motion(prev: np.ndarray, curr: np.ndarray, options: MotionOptions = MotionOptions(), *,
                    initial: tuple[float, float] | None = None, prefer=None) -> MotionEstimate:
    """Global and local motion between two consecutive frames.

    Parameters
    ----------
    prev, curr : ndarray of shape (H, W) or (H, W, C), or :class:`~rsfix.image.pyramid.Pyramid`
        Two frames of the same size: gray, RGB or RGBA; uint8, uint16 or
        float in [0, 1] (pyramids: their reduced copies are reused).
    options : MotionOptions
        The method (module docstring), window grid and sizes, and the width above which the
        frames are measured on a reduced copy (``max_width``).
    initial : (dx, dy), optional
        Expected displacement: the windows' search is centred there (``"lk"`` then skips
        its coarse stage).
    prefer : (dx, dy), optional
        ``"lk"``: the previous pair's motion, in video; the group of windows nearest it is
        chosen when it is substantial (:func:`rsfix.motion.consensus.choose_group`).

    Returns
    -------
    MotionEstimate

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> import cv2
    >>> a = cv2.GaussianBlur(rng.random((240, 320)).astype(np.float32), (0, 0), 2)
    >>> b = np.roll(a, (2, 3), axis=(0, 1))  # content moves 3 px right, 2 px down
    >>> estimate_motion(a, b).global_px.round(2).tolist()
    [3.0, 2.0]
    """
    _check_guesses(initial=initial, prefer=prefer)
    small = _reduced(prev, curr, options)
    if small is not None:
        (a, b), f = small
        est = estimate_motion(a, b, replace(options, max_width=None), prefer=_times(prefer, 1 / f),
                              initial=_times(initial, 1 / f))
        return est.scaled(f)
    prev, curr, pyramids = _checked_pair(prev, curr)
    if options.method == "exhaustive":
        return _exhaustive(prev, curr, options)
    height, width = prev.shape[:2]
    layout = layout_windows(width, height, grid=options.grid, template=options.template, search=options.search)
    coarse = None
    if options.method == "lk" and initial is None:
        prev, curr = luma_u8(prev), luma_u8(curr)  # once, for the coarse stage and the windows
        coarse = coarse_displacement(*(pyramids or (prev, curr)))
        initial = coarse.displacement_px if coarse.matched else None
    # windows of another motion than the coarse stage's may not converge from its guess: also from zero
    second = (0.0, 0.0) if coarse is not None and initial is not None else None
    tracks = _track(prev, curr, layout, initial, options, second)
    if options.method == "paper":
        return _paper_vote(tracks, layout, options)
    return _or_whole_frame(_by_agreement(tracks, layout, (width, height), initial, prefer, options, coarse),
                           prev, curr, coarse)


def _or_whole_frame(est: MotionEstimate, prev, curr, coarse) -> MotionEstimate:
    """``est``, or where it found no motion because too few windows were textured to vote (not because they
    disagree), the whole frame's translation (:mod:`rsfix.motion.whole`) if the frames match by one."""
    if est.global_px is None and coarse is not None and int(est.tracked.sum()) < MIN_GROUP:
        moved = whole_frame_translation(prev, curr, coarse)
        if moved is not None:
            return replace(est, global_px=moved, reason="", whole_frame=True)
    return est


def _check_guesses(**guesses) -> None:
    """Each given guess is a finite displacement."""
    for name, v in guesses.items():
        if v is not None and not _finite_pair(v):
            raise InputError(f"{name} {v!r}: give a finite displacement (dx, dy) in pixels, or None")


def _checked_pair(prev, curr):
    """The two frames as arrays of the same shape, and the pair of pyramids they came from (or None)."""
    pyramids = (prev, curr) if isinstance(prev, Pyramid) and isinstance(curr, Pyramid) else None
    if pyramids is not None:
        prev, curr = prev.base, curr.base
    prev, curr = check_image(prev, "prev"), check_image(curr, "curr")
    if prev.shape != curr.shape:
        raise InputError(
            f"frames have different shapes {prev.shape} and {curr.shape}: both must be the same size and type"
        )
    return prev, curr, pyramids


def _finite_pair(v) -> bool:
    try:
        a = np.asarray(v, np.float64)
    except (TypeError, ValueError):
        return False
    return a.shape == (2,) and bool(np.isfinite(a).all())


def _times(v, f: float):
    return None if v is None else (float(v[0]) * f, float(v[1]) * f)


#: A frame is not reduced (``MotionOptions.max_width``) below this many rows.
MIN_ROWS = 120


def _reduced(prev, curr, options: MotionOptions):
    """Both frames as pyramids from the level at most ``options.max_width`` wide, and the factor back to
    full resolution; None when the frames are measured as they are."""
    w = options.max_width
    if options.method != "lk" or w is None or options.template is not None or options.search is not None:
        return None
    if len(prev.shape) < 2 or len(curr.shape) < 2 or prev.shape[1] <= w \
            or tuple(prev.shape[:2]) != tuple(curr.shape[:2]):
        return None  # as they are (and check_image says what is wrong with them)
    # wide and short frames (a strip, a slit scan) keep their rows: the windows need them
    a = (prev if isinstance(prev, Pyramid) else Pyramid(check_image(prev, "prev"))).reduced(w, min_height=MIN_ROWS)
    b = (curr if isinstance(curr, Pyramid) else Pyramid(check_image(curr, "curr"))).reduced(w, min_height=MIN_ROWS)
    if a.shape[1] == prev.shape[1]:
        return None
    return (a, b), float(2 ** round(np.log2(prev.shape[1] / a.shape[1])))  # a level's pixel is 2^k of the frame's


def _exhaustive(prev: np.ndarray, curr: np.ndarray, options: MotionOptions) -> MotionEstimate:
    p = luma_255(prev)
    c = luma_255(curr)
    d, rect = exhaustive_search(p, c, template=options.template)
    tmpl = p[rect[1]:rect[1] + rect[3], rect[0]:rect[0] + rect[2]]
    ok = bool(tmpl.std() > 1e-3)
    return MotionEstimate(d if ok else None, d.reshape(1, 2), np.array([ok]),
                          np.array([rect]), "exhaustive", "" if ok else "the template is flat (no texture)")


def _track(prev, curr, layout: WindowLayout, initial, options: MotionOptions, also_from=None):
    """LK on the bounding box of the search windows, widened by the initial guess (luma and pyramids
    then cost only what the windows can see)."""
    height, width = prev.shape[:2]
    x0, y0, x1, y1 = layout.bounds
    if initial is not None:
        gx, gy = float(initial[0]), float(initial[1])
        x0, x1 = min(x0, x0 + int(np.floor(gx))), max(x1, x1 + int(np.ceil(gx)))
        y0, y1 = min(y0, y0 + int(np.floor(gy))), max(y1, y1 + int(np.ceil(gy)))
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(width, x1), min(height, y1)
    p = luma_u8(prev[y0:y1, x0:x1])
    c = luma_u8(curr[y0:y1, x0:x1])
    return track_windows(p, c, layout.shifted(-x0, -y0), initial=initial, options=options.lk, also_from=also_from)


def _paper_vote(tracks, layout: WindowLayout, options: MotionOptions) -> MotionEstimate:
    """``method="paper"``: PMVselect over the windows valid by their own texture and residual."""
    g, _ = pmv_select(tracks.displacements, tracks.valid)
    reason = "" if g is not None else _no_motion_reason(tracks, options)
    return MotionEstimate(g, tracks.displacements, tracks.valid, layout.templates, "paper", reason,
                          np.where(tracks.valid, 0, -1))


def _no_motion_reason(tracks, options: MotionOptions) -> str:
    if np.all(tracks.texture < options.lk.min_texture):
        return "every template window is flat (no texture to track)"
    return "no template window was tracked consistently"


def _smooth_joining(tracks, centres, candidates, valid, inside, width: int, centre) -> np.ndarray:
    """The smooth windows that matched precisely (:func:`rsfix.motion.lk.precise`) and agree with the chosen group
    ``valid`` of the textured ``candidates``: grouped with them, in the group that holds every one of the chosen.
    They join the group, not its vote (a blurred frame's few textured windows agree; the field of its turn is fitted
    to every window that shows it, :func:`rsfix.rs.rotation.window_rotation`)."""
    extra = tracks.smooth & inside & ~candidates
    joined = np.zeros(len(valid), bool)
    if not extra.any():
        return joined
    labels = group_windows(tracks.displacements, centres, candidates | extra, width, centre)
    mine = labels[valid]
    if (mine >= 0).all() and (mine == mine[0]).all():
        joined = extra & (labels == mine[0])
    return joined


def _by_agreement(tracks, layout: WindowLayout, size, initial, prefer, options: MotionOptions,
                  coarse) -> MotionEstimate:
    """The chosen group's PMVselect vote, or no motion with the reason."""
    width, height = size
    # a window counts when it is usable and its template, moved by its vector, is still in the frame
    t = layout.templates.astype(np.float64)
    d = np.nan_to_num(tracks.displacements, nan=np.inf)
    inside = ((t[:, 0] + d[:, 0] >= 0) & (t[:, 1] + d[:, 1] >= 0) & (t[:, 0] + t[:, 2] + d[:, 0] <= width)
              & (t[:, 1] + t[:, 3] + d[:, 1] <= height))
    candidates = tracks.usable & inside
    centre = ((width - 1) / 2.0, (height - 1) / 2.0)  # the principal point: a turning pinhole's field is about it
    labels = group_windows(tracks.displacements, layout.centres, candidates, width, centre)
    chosen, reason = choose_group(labels, tracks.displacements, int(candidates.sum()), prefer, width)
    if chosen is None and tracks.smooth is not None and (tracks.smooth & inside).any():
        # no consensus among the textured windows: the smooth ones that matched precisely join (a blurred frame)
        wider = (tracks.usable | tracks.smooth) & inside
        labels2 = group_windows(tracks.displacements, layout.centres, wider, width, centre)
        chosen2, reason2 = choose_group(labels2, tracks.displacements, int(wider.sum()), prefer, width)
        if chosen2 is not None:
            candidates, labels, chosen, reason = wider, labels2, chosen2, reason2
    if chosen is None and not candidates.any():
        reason = _no_motion_reason(tracks, options)
    valid = labels == chosen if chosen is not None else np.zeros(len(labels), bool)
    # the vote: the group's windows that also match well (the paper's residual test), if there are enough
    good = valid & (tracks.residual <= options.lk.max_residual)
    if chosen is not None and tracks.smooth is not None:
        joined = _smooth_joining(tracks, layout.centres, candidates, valid, inside, width, centre)
        candidates, valid, labels = candidates | joined, valid | joined, np.where(joined, chosen, labels)
    if chosen is not None and good.sum() < 3 and coarse is not None and not coarse.matched:
        # neither the whole frames nor the windows' own content match: agreement alone is not evidence
        chosen, reason = None, (f"the frames do not match (coarse response {coarse.response:.2f}) and the windows' "
                                "content differs")
        valid = np.zeros(len(labels), bool)
    g, voted = pmv_select(tracks.displacements, good if good.sum() >= 3 else valid) if chosen is not None else \
        (None, None)
    return MotionEstimate(g, tracks.displacements, valid, layout.templates, "lk", reason, labels,
                          coarse.displacement_px if coarse is not None and coarse.matched else None, voted, candidates)
