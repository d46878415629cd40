"""Lucas-Kanade template tracking: one sub-pixel displacement per window (Eq. 11-12).

Built on OpenCV's pyramidal, iterative, translation-only Lucas-Kanade
(``cv2.calcOpticalFlowPyrLK``; speed and accuracy in ``docs/log/design-notes.md``).
The pyramid depth is chosen so that a displacement up to the search window's
reach converges (coarse-to-fine), and each window gets a validity flag from

* texture: the smallest eigenvalue of the template's mean structure tensor
  (flat windows cannot be tracked),
* residual: mean absolute difference between the template and the tracked
  patch, relative to the template's contrast,
* reach: the tracked template must stay inside its search window.

Luma is uint8 here (OpenCV's tracker takes 8-bit images; its bilinear sampling
with 14-bit weights keeps sub-pixel precision).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..options import LKOptions
from .windows import WindowLayout

__all__ = ["WindowTracks", "track_windows", "pyramid_levels", "NOISE_FLOOR", "precise"]

#: The least noise a window's match is taken to have, in grey levels (rms): 8-bit rounding alone gives 0.29.
NOISE_FLOOR = 0.5
#: Gaussian noise's rms over its mean absolute value.
_RMS_PER_MAD = 1.2533


@dataclass(frozen=True)
class WindowTracks:
    """Per-window result of :func:`track_windows`.

    Attributes
    ----------
    displacements : ndarray of shape (K, 2)
        ``(dx, dy)`` in pixels: template content at (x, y) in the previous
        frame is at (x + dx, y + dy) in the current one.
    valid : ndarray of shape (K,), bool
        The paper's validity: usable and a small residual.
    texture, residual : ndarray of shape (K,)
        The quantities the validity flag was computed from.
    usable : ndarray of shape (K,), bool
        Tracked, textured and inside the search window, whatever the residual.
    smooth : ndarray of shape (K,), bool, optional
        Tracked and inside, below the texture threshold but matched precisely enough to count
        (:func:`textured`): the vote takes them when the textured windows make no consensus.
    """

    displacements: np.ndarray
    valid: np.ndarray
    texture: np.ndarray
    residual: np.ndarray
    usable: np.ndarray
    smooth: np.ndarray | None = None


def pyramid_levels(template: tuple[int, int], reach_px: float) -> int:
    """Pyramid depth so that coarse-to-fine LK converges up to ``reach_px``.

    One level converges for displacements up to about half the template;
    level ``L`` multiplies that by ``2**L``, so levels ``0..L`` together reach
    ``half * (2**(L+1) - 1)``.
    """
    half = max(1.0, min(template) / 2.0)
    if reach_px <= half:
        return 0
    return max(0, int(math.ceil(math.log2(reach_px / half + 1.0))) - 1)


def template_stack(image: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """The (K, n, m) stack of equal-size rectangles ``(x, y, m, n)`` of ``image``, as float32."""
    m, n = int(rects[0, 2]), int(rects[0, 3])
    ys = rects[:, 1, None, None] + np.arange(n)[None, :, None]
    xs = rects[:, 0, None, None] + np.arange(m)[None, None, :]
    return image[ys, xs].astype(np.float32)


def structure_min_eig(stack: np.ndarray) -> np.ndarray:
    """Smallest eigenvalue of each template's mean structure tensor (central differences)."""
    gx = (stack[:, 1:-1, 2:] - stack[:, 1:-1, :-2]) * 0.5
    gy = (stack[:, 2:, 1:-1] - stack[:, :-2, 1:-1]) * 0.5
    a = (gx * gx).mean(axis=(1, 2))
    b = (gx * gy).mean(axis=(1, 2))
    c = (gy * gy).mean(axis=(1, 2))
    return (a + c) / 2 - np.sqrt(((a - c) / 2) ** 2 + b * b)


def track_windows(prev: np.ndarray, curr: np.ndarray, layout: WindowLayout, *,
                  initial: tuple[float, float] | None = None, options: LKOptions = LKOptions(),
                  also_from: tuple[float, float] | None = None) -> WindowTracks:
    """Track every template of ``layout`` from ``prev`` to ``curr``.

    Parameters
    ----------
    prev, curr : ndarray of shape (H, W), uint8
        Luma of the two frames (or of the same crop of both; ``layout`` is in
        the arrays' coordinates).
    layout : WindowLayout
        Template and search windows (:func:`rsfix.motion.windows.layout_windows`).
    initial : (dx, dy), optional
        Expected displacement; the search starts there (re-centring on a
        previous estimate), and the reach test is relative to it.
    options : LKOptions
    also_from : (dx, dy), optional
        A second start: each window is also tracked from there (in the same call, so at
        almost no cost) and keeps the usable result with the smaller residual.

    Returns
    -------
    WindowTracks
    """
    k = layout.count
    starts = [np.zeros(2) if initial is None else np.asarray(initial, dtype=np.float64)]
    if also_from is not None:
        starts.append(np.asarray(also_from, dtype=np.float64))
    init = np.repeat(np.array(starts), k, axis=0)                               # (S K, 2)
    disp, tracked, err = _lk(prev, curr, layout, init, options)
    texture, mad = _template_quality(prev, layout.templates, len(starts))
    # Lost points report no usable error (OpenCV may leave it uninitialised,
    # even a signalling NaN): take it only where the point was tracked.
    err_px = np.full(len(tracked), np.inf)
    err_px[tracked] = err.ravel()[tracked]
    residual = err_px / (mad + 1e-6)
    inside = _within_reach(disp - init, np.tile(layout.reach.astype(np.float64), (len(starts), 1)))
    followed = tracked & np.isfinite(disp).all(axis=1) & inside
    usable = followed & (texture >= options.min_texture)
    smooth = followed & ~usable & precise(texture, err_px, layout.templates, options)
    pick = np.arange(k)
    if len(starts) > 1:  # per window: a usable result first, then the smaller residual
        score = np.where(usable, residual, np.inf).reshape(len(starts), k)
        best = np.argmin(score, axis=0)
        pick = best * k + np.arange(k)
    return WindowTracks(disp[pick], usable[pick] & (residual[pick] <= options.max_residual), texture[pick],
                        residual[pick], usable[pick], smooth[pick])


def _lk(prev: np.ndarray, curr: np.ndarray, layout: WindowLayout, init: np.ndarray, options: LKOptions):
    """OpenCV's pyramidal LK of every template centre (once per start, ``init`` (S K, 2)): the displacements,
    whether each point was tracked, and OpenCV's error."""
    t = layout.templates
    m, n = int(t[0, 2]), int(t[0, 3])
    start = np.tile(layout.centres.astype(np.float32), (len(init) // layout.count, 1)).reshape(-1, 1, 2)
    levels = pyramid_levels((m, n), float(layout.reach.max()))
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, options.max_iterations, options.epsilon_px)
    win = (m | 1, n | 1)  # odd, so the window is centred on the template centre
    guess = start + init.astype(np.float32).reshape(-1, 1, 2)
    flags = cv2.OPTFLOW_USE_INITIAL_FLOW
    fwd, status, err = cv2.calcOpticalFlowPyrLK(prev, curr, start, guess.copy(), winSize=win, maxLevel=levels,
                                                criteria=crit, flags=flags)
    return (fwd - start).reshape(-1, 2).astype(np.float64), status.ravel() == 1, err


def _template_quality(prev: np.ndarray, templates: np.ndarray, starts: int) -> tuple[np.ndarray, np.ndarray]:
    """Each template's texture (:func:`structure_min_eig`) and mean absolute deviation, repeated per start."""
    stack = template_stack(prev, templates)
    texture = np.tile(structure_min_eig(stack).astype(np.float64), starts)
    # OpenCV's err is the mean absolute difference between the template and the
    # tracked patch; relate it to the template's own mean absolute deviation.
    mad = np.tile(np.abs(stack - stack.mean(axis=(1, 2), keepdims=True)).mean(axis=(1, 2)), starts)
    return texture, mad


def precise(texture: np.ndarray, err_levels: np.ndarray, templates: np.ndarray, options: LKOptions) -> np.ndarray:
    """Windows whose displacement precision ``sigma / sqrt(N lambda_min)`` is within
    :attr:`LKOptions.precision_px`, sigma being the match's own error (OpenCV's mean absolute difference, as an
    rms), at least :data:`NOISE_FLOOR`.  A window whose content moved as a whole matches to its noise, so smooth
    content that matches exactly counts; a flat or noisy window does not."""
    n = float(templates[0, 2] * templates[0, 3])
    sigma = np.maximum(np.where(np.isfinite(err_levels), err_levels, np.inf) * _RMS_PER_MAD, NOISE_FLOOR)
    return sigma / np.sqrt(n * np.maximum(texture, 1e-12)) <= options.precision_px


def _within_reach(rel: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Displacements from the start (``rel``) the search window allows (``reach``: left, right, up, down)."""
    return ((rel[:, 0] >= -reach[:, 0]) & (rel[:, 0] <= reach[:, 1])
            & (rel[:, 1] >= -reach[:, 2]) & (rel[:, 1] <= reach[:, 3]))
