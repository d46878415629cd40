"""Shot boundaries: where the match between consecutive frames collapses after motion compensation.

For each pair, on the small lumas of the coarse stage (:func:`rsfix.motion.coarse.small_luma`):
the phase-correlation response of the dominant translation, plus the normalised correlation of
the two frames' band-passed detail (difference of Gaussians) once that translation is
compensated.  Within a shot both are high (one frame is the other, moved); across a cut both
collapse.  A fast zoom through fine texture collapses them too (a translation cannot compensate
it), so a cut must also change the content: the luma histograms (32 bins) must differ by
:data:`CUT_HISTOGRAM` (half the L1 distance; a zoom keeps the histogram).  Measured on the shared
real pairs (hand-held, vehicle and rendered footage; rolling shutter, parallax, blur): within a
shot the score was at least 0.55 and the histogram distance at most 0.11; between frames of
different sequences (182 pairs) the score was at most 0.28 and the distance at least 0.20, hence
the thresholds.  (The approach of PySceneDetect's content detector, with the motion taken out first.)  A jump cut
to another place of the same scene keeps the histogram and often overlaps the shot before: it is found as a jump
of the view that no camera makes in one frame (:class:`ShotDetector`).

A flash is not a cut of the camera's path: the light jumps (:data:`LIGHT_JUMP`) and, within
:data:`FLASH_FRAMES` frames, jumps back to the light of the frame before it, which the frame after the flash
matches (:class:`Boundary`'s ``bridge``).  Brightness constancy fails only across the lit frames, so the motion is
measured across them, from the frame before the flash to the frame after, and the flash frames are corrected
with it: the camera's path and the neighbours' motion see both sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..motion.coarse import _hanning, small_luma

__all__ = ["CUT_SCORE", "CUT_HISTOGRAM", "FLASH_FRAMES", "bridged_between", "match_score", "histogram_distance",
           "Boundary", "ShotDetector"]

#: A pair whose :func:`match_score` is below this, and
CUT_SCORE = 0.4
#: whose :func:`histogram_distance` is above this, is a cut.
CUT_HISTOGRAM = 0.15


def _detail(small: np.ndarray) -> np.ndarray:
    return cv2.GaussianBlur(small, (0, 0), 0.8) - cv2.GaussianBlur(small, (0, 0), 2.5)


def match_score(prev_small: np.ndarray, curr_small: np.ndarray) -> float:
    """Phase-correlation response plus the motion-compensated correlation of detail (about -1..2)."""
    return _match(prev_small, curr_small)[0]


def _match(prev_small: np.ndarray, curr_small: np.ndarray) -> tuple[float, np.ndarray | None]:
    """:func:`match_score` and the dominant translation it compensated (small-luma px; None: none found)."""
    h, w = prev_small.shape
    (dx, dy), response = cv2.phaseCorrelate(prev_small, curr_small, _hanning(w, h))
    if not np.isfinite([dx, dy, response]).all():
        return -1.0, None
    m = np.float32([[1, 0, dx], [0, 1, dy]])
    seen = cv2.warpAffine(np.ones((h, w), np.uint8), m, (w, h), flags=cv2.INTER_NEAREST, borderValue=0)
    seen = cv2.erode(seen, np.ones((5, 5), np.uint8)) > 0
    if seen.sum() < 50:
        return float(response) - 1.0, np.array([dx, dy])
    a = cv2.warpAffine(_detail(prev_small), m, (w, h), flags=cv2.INTER_LINEAR)[seen]
    b = _detail(curr_small)[seen]
    a, b = a - a.mean(), b - b.mean()
    zncc = float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum() + 1e-9))
    return float(response) + zncc, np.array([dx, dy])


def histogram_distance(prev_small: np.ndarray, curr_small: np.ndarray) -> float:
    """Half the L1 distance of the two 32-bin luma histograms (0: the same, 1: disjoint)."""
    a = np.histogram(prev_small, 32, (0, 256))[0] / prev_small.size
    b = np.histogram(curr_small, 32, (0, 256))[0] / curr_small.size
    return float(0.5 * np.abs(a - b).sum())


#: A match that collapses (below :data:`CUT_SCORE`) right after a pair that matched at least this well is a cut
#: even where the histogram stays (a jump to another place of the same scene; a zoom's match fades over frames).
SUDDEN_FROM = 1.0
#: A jump cut: the pair's translation differs from the pair before it by more than this share of the frame's
#: smaller side ...
JUMP_SHARE = 1 / 6
#: ... and by more than this many times the shot's median change from one pair to the next (a vibrating camera).
JUMP_FACTOR = 4.0


#: A change of the mean luma by more than this share of the brighter frame (or :data:`LIGHT_HEADROOM`), and by more
#: than :data:`LIGHT_JUMP_LEVELS`, from one frame to the next is a change of light (a flash, a lamp switched on): no
#: motion is measured across it (brightness constancy fails there); auto exposure changes far more slowly.
LIGHT_JUMP = 0.2
LIGHT_JUMP_LEVELS = 20.0
#: ... or by more than this share of the darker frame's headroom (255 less its mean): a flash on a bright scene
#: clips, and cannot raise its mean by a fifth (a fresh case: 201 -> 247 levels, the histogram all changed).
LIGHT_HEADROOM = 0.5


def _light_jump(prev_small: np.ndarray, curr_small: np.ndarray, moved: np.ndarray | None = None) -> bool:
    """Whether the light changed: the mean luma of the content both frames show (``moved``: the translation
    :func:`_match` found; without it, the whole frames), so that a pan onto brighter content is no change of light
    (a pan at 50 fps whose mean rose 83 -> 104 levels was taken for a flash)."""
    a, b = _shared_means(prev_small, curr_small, moved)
    change = abs(a - b)
    return change > LIGHT_JUMP_LEVELS and change > min(LIGHT_JUMP * max(a, b), LIGHT_HEADROOM * (255.0 - min(a, b)))


def _shared_means(prev_small: np.ndarray, curr_small: np.ndarray, moved: np.ndarray | None) -> tuple[float, float]:
    """The two frames' mean luma over what both show, ``prev_small`` moved by ``moved`` (whole pixels); the whole
    frames' where there is no translation or the overlap is under a quarter of the frame."""
    h, w = prev_small.shape
    if moved is not None:
        dx, dy = (int(round(float(v))) for v in moved)
        if abs(dx) * 2 < w and abs(dy) * 2 < h and (w - abs(dx)) * (h - abs(dy)) * 4 >= w * h:
            a = prev_small[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)]
            b = curr_small[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)]
            return float(a.mean()), float(b.mean())
    return float(prev_small.mean()), float(curr_small.mean())


#: A flash lights at most this many frames: a light jump that jumps back within them, to a frame that matches the
#: frame before the first jump, is a flash (no cut); one that lasts longer is a new light, and a cut.
FLASH_FRAMES = 2


def bridged_between(bridged, first: int, last: int) -> bool:
    """Whether a pair from ``first`` to ``last`` (pair indices, inclusive, either order) is in ``bridged``, a flash's
    bridged pairs: the camera's path through a lit frame is not seen, so the two sides are measured apart."""
    return any(k in bridged for k in range(min(first, last), max(first, last) + 1))


@dataclass(frozen=True)
class Boundary:
    """What lies between the previous frame and this one (:meth:`ShotDetector.step`).

    Attributes
    ----------
    cut : bool
        A new shot starts here, as far as is known now: a change of light (``light``) may still turn out a flash.
    light : bool
        The light jumped (:data:`LIGHT_JUMP`; ``cut`` is then True): no motion is measured across it.
    bridge : int
        0, or this frame ends a flash: it continues the frame ``bridge`` frames before it (the light is back,
        the two match); the frames between were lit.  The motion is measured from that frame to this one and
        stands for every pair between; no cut lies between them, even where an earlier :class:`Boundary` said so.
    """

    cut: bool = False
    light: bool = False
    bridge: int = 0


class ShotDetector:
    """Feed frames' lumas in order; :meth:`step` says what lies between each frame and the one before (:meth:`push`:
    whether a new shot starts): a cut where the match collapses and the content changes (module docstring), or
    collapses suddenly (:data:`SUDDEN_FROM`), where the light jumps (:data:`LIGHT_JUMP`), or where the view jumps
    (a jump cut in one place: the two frames match, moved by far more than the camera's motion just before could
    change in one frame, :data:`JUMP_SHARE`, :data:`JUMP_FACTOR`); a flash (the light back within
    :data:`FLASH_FRAMES` frames) bridged."""

    def __init__(self) -> None:
        self._prev: np.ndarray | None = None
        self._moved: np.ndarray | None = None  # the last pair's translation (small-luma px), within the shot
        self._changes: list[float] = []  # the shot's changes of translation from one pair to the next
        self._score: float | None = None  # the last pair's match_score, within the shot
        # before a light jump: the frame before it (small luma), frames since, the shot's changes then
        self._lit: tuple[np.ndarray, int, list[float]] | None = None

    @property
    def lit_since(self) -> int:
        """Frames pushed since the frame before a light jump that may still turn out a flash (0: none)."""
        return 0 if self._lit is None or self._lit[1] >= FLASH_FRAMES + 1 else self._lit[1]

    def push(self, luma: np.ndarray) -> bool:
        """True when a cut lies between the previous frame and this one (never for the first frame)."""
        return self.step(luma).cut

    def step(self, luma: np.ndarray) -> Boundary:
        """The :class:`Boundary` between the previous frame and this one (no cut before the first frame)."""
        small, _ = small_luma(luma)
        prev, self._prev = self._prev, small
        if prev is None or prev.shape != small.shape:
            self._moved, self._changes, self._score, self._lit = None, [], None, None
            return Boundary()
        lit, self._lit = self._lit, None
        if lit is not None and lit[1] >= FLASH_FRAMES + 1:
            lit = None  # the light stayed: a new light, the cut stands
        score, moved = _match(prev, small)
        sudden = self._score is not None and self._score >= SUDDEN_FROM  # the pair before matched well
        cut = score < CUT_SCORE and (sudden or histogram_distance(prev, small) > CUT_HISTOGRAM)
        jumped = _light_jump(prev, small, moved if score >= CUT_SCORE else None)
        light = not cut and jumped  # the view held, the light changed: its match still counts
        if lit is not None and (light or cut):  # the lit frame's match may collapse too (clipped detail)
            bridge = self._bridge(lit, small)
            if bridge:
                return Boundary(bridge=bridge)
        if lit is not None and not cut:
            self._lit = (lit[0], lit[1] + 1, lit[2])  # the flash may still end
        elif jumped:  # (a flash may collapse the match too: clipped detail)
            self._lit = (prev, 1, list(self._changes))
        self._score = None if cut else score
        cut = cut or light
        if not cut and moved is not None and self._moved is not None:
            change = float(np.hypot(*(moved - self._moved)))
            limit = max(JUMP_SHARE * min(small.shape), JUMP_FACTOR * float(np.median(self._changes or [0.0])))
            cut = change > limit
            if not cut:
                self._changes = (self._changes + [change])[-30:]
        self._moved = None if cut or score < CUT_SCORE else moved
        if cut:
            self._changes = []
        return Boundary(cut=bool(cut), light=bool(light))

    def _bridge(self, lit: tuple[np.ndarray, int, list[float]], small: np.ndarray) -> int:
        """Frames back to the frame before the flash where this frame ends one (its light back, the two matching),
        else 0; the shot's state then continues from before the flash."""
        before, since, changes = lit
        score, moved = _match(before, small)
        if score < CUT_SCORE:  # (not the histogram: a pan over bright and dark changes it in two frames)
            return 0
        if _light_jump(before, small, moved):
            return 0
        bridge = since + 1
        self._score, self._changes = score, changes
        self._moved = None if moved is None else moved / bridge
        return bridge
