"""Displacements of bands of rows between two frames: each is the path's increment over one frame
period starting at that band's read instant (``docs/conventions.md``)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..image.pyramid import Pyramid
from ..motion.coarse import coarse_displacement

__all__ = ["BandMotion", "BandColumns", "measure_bands", "reduce_for_bands", "BANDS"]

#: Bands of rows per frame.
BANDS = 8
#: Frames wider than this are measured on a reduced copy.
WORK_WIDTH_PX = 640


@dataclass(frozen=True)
class BandColumns:
    """Per band, a weighted mean of the points it kept (those near its median) and where they lie: their mean
    ``dx_px``, and their mean column ``x_px`` (about 0: :func:`_columns`) and squared column ``x2_px2`` from the
    frame's centre column (NaN where too few are kept; :func:`measure_bands` with ``columns=True``).

    A turn ``theta`` moves content at ``(x, y)`` from the centre of a pinhole of focal length ``f`` by
    ``dx = -f theta_y (1 + x^2 / f^2) + y theta_z + x y theta_x / f`` (to first order in the angle), a
    parabola across a band whose ends lie several px from its middle at a wide lens.  A weighted mean of the
    points is that flow at their weighted mean ``x`` and ``x^2`` exactly, where a median across the band (its
    ``displacements``) stands for a share of the growth off-centre that depends on which points matched.
    """

    dx_px: np.ndarray
    x_px: np.ndarray
    x2_px2: np.ndarray


@dataclass(frozen=True)
class BandMotion:
    """Per band of one pair: centre row (in the first frame), displacement (dx, dy) in px, and validity; and
    ``roll``, the roll angle (rad) the band's left and right halves show between the frames,
    ``-(dy_right - dy_left) / (x_right - x_left)`` (NaN where a half has too few points;
    ``docs/conventions.md``); ``columns``: the points' mean dx and where they lie (:class:`BandColumns`; None
    unless asked).
    """

    rows: np.ndarray
    displacements: np.ndarray
    valid: np.ndarray
    roll: np.ndarray | None = None
    columns: BandColumns | None = None


def reduce_for_bands(image) -> tuple[np.ndarray, float]:
    """The luma halved until at most :data:`WORK_WIDTH_PX` wide, and the factor it was reduced by; ``image`` may
    be a :class:`~rsfix.image.pyramid.Pyramid`."""
    pyr = image if isinstance(image, Pyramid) else Pyramid(image)
    k = pyr.halvings(WORK_WIDTH_PX)
    return pyr.level(k), float(2 ** k)


def measure_bands(prev: np.ndarray, curr: np.ndarray, bands: int = BANDS, points: int = 12, *,
                  reduced=None, guess_px: tuple[float, float] | None = None,
                  columns: bool = False) -> BandMotion | None:
    """Each band's median LK displacement over ``points`` points across its centre row (None: no match).

    Rows and displacements are in the frames' pixels; frames wider than :data:`WORK_WIDTH_PX` are
    measured on a half-size copy (or smaller) for speed.  ``reduced``: both frames'
    :func:`reduce_for_bands`, if the caller has them (video reduces each frame once for two pairs).
    ``guess_px``: the pair's displacement if already measured (the video tracker's), which replaces
    the coarse stage as the points' start.  ``columns``: also each band's :class:`BandColumns` (the gyro
    sync's; about 0.1 ms a pair).
    """
    (a, scale), (b, _) = reduced if reduced is not None else (reduce_for_bands(prev), reduce_for_bands(curr))
    h, w = a.shape
    if guess_px is None:
        coarse = coarse_displacement(a, b)
        if not coarse.matched:
            return None
        start = np.asarray(coarse.displacement_px, np.float64)
    else:
        start = np.asarray(guess_px, np.float64) / scale
    win = max(15, (min(h, w) // 24) | 1)
    margin = win + abs(start[0]) + 2
    xs = np.linspace(margin, w - 1 - margin, points) if w > 2 * margin + points else np.linspace(win, w - win, points)
    rows = (np.arange(bands) + 0.5) * h / bands
    p0 = np.array([[x, r] for r in rows for x in xs], np.float32).reshape(-1, 1, 2)
    guess = p0 + start.astype(np.float32)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 0.01)
    p1, st, err = cv2.calcOpticalFlowPyrLK(a, b, p0, guess.copy(), winSize=(win, win), maxLevel=3, criteria=crit,
                                           flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    d = (p1 - p0).reshape(bands, points, 2).astype(np.float64)
    ok = (st.reshape(bands, points) == 1) & np.isfinite(d).all(axis=2)
    ok &= (p1.reshape(bands, points, 2)[..., 1] >= 0) & (p1.reshape(bands, points, 2)[..., 1] <= h - 1)
    # per band: the median of its points, then the median of those close to it (vectorised over bands); a roll
    # tilts a band's dy along x (by 5 px across 320 at 2 degrees), so "close" is to the band's line, whose slope
    # the halves give (a tolerance about one value dropped every band that turned by more than 1.3 degrees)
    need = max(3, points // 3)
    half = max(2, need // 2)
    xc = (w - 1) / 2.0
    with np.errstate(all="ignore"):  # a band with no point left: NaN, not valid
        close = ok
        for _ in range(2):  # the slope from every matched point, then from the close ones
            slope = np.nan_to_num(-_halves_roll(d, close, xs, half))
            flat = d.copy()
            flat[..., 1] -= slope[:, None] * (xs - xc)  # each point's dy at the centre column
            med = _medians(flat, ok)
            close = ok & (np.hypot(*(flat - med[:, None]).transpose(2, 0, 1))
                          < 1.0 + 0.05 * np.hypot(*med.T)[:, None])
        disp = _medians(flat, close)
    valid = (ok.sum(axis=1) >= need) & (close.sum(axis=1) >= need)
    disp[~valid] = np.nan
    roll = _halves_roll(d, close & valid[:, None], xs, half)
    cols = None
    if columns:
        cols = _columns(d[..., 0], close & valid[:, None], xs - xc, need, scale, _x_precision(a, xs, rows, win))
    # a pyramid level's pixel (x, y) covers the frame's (2x + 0.5, 2y + 0.5)
    return BandMotion((rows + 0.5) * scale - 0.5, disp * scale, valid, roll, cols)


def _x_precision(image: np.ndarray, xs: np.ndarray, rows: np.ndarray, win: int) -> np.ndarray:
    """How precisely LK places each point (``xs`` across each of ``rows``) in x: ``1 / [G^-1]_xx``, ``G`` the
    structure tensor of ``image`` over the point's window, (B, P) (its noise's variance is about the image's over
    this).  A band's points differ by 4x in their error where its texture does."""
    g = image.astype(np.float32)
    gx, gy = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3) / 8, cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3) / 8
    yi = np.clip(np.round(rows).astype(int), 0, g.shape[0] - 1)[:, None]
    xi = np.clip(np.round(xs).astype(int), 0, g.shape[1] - 1)[None, :]
    sxx, syy, sxy = (cv2.boxFilter(m, -1, (win, win))[yi, xi].astype(np.float64) for m in (gx * gx, gy * gy, gx * gy))
    return np.maximum(sxx * syy - sxy ** 2, 0.0) / np.maximum(syy, 1e-9)


def _columns(dx: np.ndarray, keep: np.ndarray, u: np.ndarray, need: int, scale: float,
             precision: np.ndarray) -> BandColumns:
    """The :class:`BandColumns` of bands whose points' dx (B, P) lie at columns ``u`` (P,) from the centre
    (reduced pixels, ``scale`` the reduction): the weighted mean of the points ``keep`` (B, P) selects.

    Each point is weighed by its ``precision`` (:func:`_x_precision`), levelled off at four times the pair's
    median (where the image's noise no longer limits it), and by ``1 - lambda u`` (``lambda`` per band), which
    brings the weighted mean column to the centre: the dx's tilt across the band, ``x y theta_x / f`` or
    whatever else tilts it in real footage (a lens's distortion, parallax), then drops out.  Any weights keep the
    mean exact: the flow at the weighted mean ``u`` and ``u^2``.  Vectorised over the bands."""
    p0 = 4.0 * float(np.median(precision[keep])) if keep.any() else 1.0
    w = keep * (precision / (1.0 + precision / max(p0, 1e-12)))
    with np.errstate(all="ignore"):
        lam = np.nan_to_num((w @ u) / (w @ (u * u)))
    w = w * np.clip(1.0 - lam[:, None] * u, 0.0, None)
    n, total = (w > 0).sum(axis=1), w.sum(axis=1)
    with np.errstate(all="ignore"):  # a band with too few kept: NaN
        mean = np.stack([(np.where(keep, dx, 0.0) * w).sum(axis=1), w @ u, w @ (u * u)], -1) / total[:, None]
    mean[(n < need) | ~(total > 0)] = np.nan
    return BandColumns(mean[:, 0] * scale, mean[:, 1] * scale, mean[:, 2] * scale ** 2)


def _medians(values: np.ndarray, use: np.ndarray) -> np.ndarray:
    """Per row of ``values`` (B, P) or (B, P, C), the median of the entries ``use`` (B, P) selects, as
    ``np.median`` gives it (NaN where none): one sort for all rows (``np.nanmedian`` of arrays this small went
    through masked arrays, 40 us a call)."""
    v = values if values.ndim == 3 else values[..., None]
    sel = np.broadcast_to(use[..., None], v.shape)
    s = np.sort(np.where(sel, v, np.inf), axis=1)  # the unselected sort last
    n = use.sum(axis=1)
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    r = np.arange(len(v))
    with np.errstate(invalid="ignore"):
        med = (s[r, np.minimum(lo, v.shape[1] - 1)] + s[r, np.minimum(hi, v.shape[1] - 1)]) / 2
    med[n == 0] = np.nan
    return med if values.ndim == 3 else med[:, 0]


def _halves_roll(d: np.ndarray, use: np.ndarray, xs: np.ndarray, need: int) -> np.ndarray:
    """Per band, the roll angle from its halves' vertical displacements (:class:`BandMotion`); the scale of the
    pixels cancels.  Vectorised over the bands (a loop of four medians per band cost 4 ms a pair at 1080p)."""
    left = xs < np.median(xs)
    sides = []
    for half in (left, ~left):
        sel = use & half[None, :]
        sides.append((sel.sum(axis=1), _medians(d[..., 1], sel), _medians(np.broadcast_to(xs, sel.shape), sel)))
    (na, ya, xa), (nb, yb, xb) = sides
    with np.errstate(all="ignore"):
        out = -(yb - ya) / (xb - xa)
    out[(na < need) | (nb < need)] = np.nan
    return out

