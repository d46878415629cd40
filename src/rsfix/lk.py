"""Lucas-Kanade template tracking: one sub-pixel displacement per window (Eq. 11-12).

Built on OpenCV's pyramidal, iterative, translation-only Lucas-Kanade
(``cv2.calcOpticalFlowPyrLK``): for 16 windows it costs about 0.3 ms at
320 x 240 and 2 ms at 1080p on one core, with errors of a few hundredths of a
pixel on textured content, which a vectorised numpy version could not beat
(it would pay per-call overhead for every iteration).  The pyramid depth is
chosen so that a displacement up to the search window's reach converges
(coarse-to-fine), and each window gets a validity flag from

* texture: the smallest eigenvalue of the template's mean structure tensor
  (flat windows cannot be tracked),
* residual: RMS difference between the template and the tracked patch,
  relative to the template's contrast,
* forward-backward consistency: tracking back from the result must return
  to the start,
* reach: the tracked template must stay inside its search window.

Luma values are on a 0..255 scale here (see :func:`rsfix.motion.estimate_motion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .windows import WindowLayout

__all__ = ["LKOptions", "WindowTracks", "track_windows", "pyramid_levels"]


@dataclass(frozen=True)
class LKOptions:
    """Tuning of the tracker and of the validity test.

    Parameters
    ----------
    max_iterations : int
        LK iterations per pyramid level.
    epsilon_px : float
        Stop iterating when the update is smaller than this.
    min_texture : float
        Minimum smallest eigenvalue of the mean structure tensor, in
        (grey levels per pixel)^2 on the 0..255 scale.
    max_residual : float
        Maximum RMS residual divided by the template's standard deviation.
    max_fb_error_px : float
        Maximum forward-backward error in pixels.
    """

    max_iterations: int = 40
    epsilon_px: float = 0.003
    min_texture: float = 1.0
    max_residual: float = 0.5
    max_fb_error_px: float = 0.25


@dataclass(frozen=True)
class WindowTracks:
    """Per-window result of :func:`track_windows`.

    Attributes
    ----------
    displacements : ndarray of shape (K, 2)
        ``(dx, dy)`` in pixels: template content at (x, y) in the previous
        frame is at (x + dx, y + dy) in the current one.
    valid : ndarray of shape (K,), bool
    texture, residual, fb_error_px : ndarray of shape (K,)
        The quantities the validity flag was computed from.
    """

    displacements: np.ndarray
    valid: np.ndarray
    texture: np.ndarray
    residual: np.ndarray
    fb_error_px: np.ndarray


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


def _to_u8(img: np.ndarray) -> np.ndarray:
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def _structure_min_eig(patch: np.ndarray) -> float:
    gy, gx = np.gradient(patch.astype(np.float64))
    a, b, c = (gx * gx).mean(), (gx * gy).mean(), (gy * gy).mean()
    return float((a + c) / 2 - math.sqrt(((a - c) / 2) ** 2 + b * b))


def track_windows(prev: np.ndarray, curr: np.ndarray, layout: WindowLayout, *,
                  initial: tuple[float, float] | None = None,
                  options: LKOptions = LKOptions()) -> WindowTracks:
    """Track every template of ``layout`` from ``prev`` to ``curr``.

    Parameters
    ----------
    prev, curr : ndarray of shape (H, W), float32
        Luma of the two frames on a 0..255 scale.
    layout : WindowLayout
        Template and search windows (:func:`rsfix.windows.layout_windows`).
    initial : (dx, dy), optional
        Expected displacement; the search starts there (re-centring on a
        previous estimate), and the reach test is relative to it.
    options : LKOptions

    Returns
    -------
    WindowTracks
    """
    k = layout.count
    t = layout.templates
    s = layout.searches
    m, n = int(t[0, 2]), int(t[0, 3])
    init = np.zeros(2) if initial is None else np.asarray(initial, dtype=np.float64)
    # Work on the bounding box of all search windows (plus the shift of the
    # initial guess): the pyramid then costs only what the windows can see.
    x0 = max(0, int(min(s[:, 0].min(), s[:, 0].min() + math.floor(init[0]))))
    y0 = max(0, int(min(s[:, 1].min(), s[:, 1].min() + math.floor(init[1]))))
    x1 = min(prev.shape[1], int(max((s[:, 0] + s[:, 2]).max(), (s[:, 0] + s[:, 2]).max() + math.ceil(init[0]))))
    y1 = min(prev.shape[0], int(max((s[:, 1] + s[:, 3]).max(), (s[:, 1] + s[:, 3]).max() + math.ceil(init[1]))))
    p8 = _to_u8(prev[y0:y1, x0:x1])
    c8 = _to_u8(curr[y0:y1, x0:x1])
    start = (layout.centres - (x0, y0)).astype(np.float32).reshape(-1, 1, 2)
    reach = layout.reach().astype(np.float64)
    levels = pyramid_levels((m, n), float(reach.max()))
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, options.max_iterations, options.epsilon_px)
    win = (m | 1, n | 1)  # odd, so the window is centred on the template centre
    guess = (start + init.astype(np.float32).reshape(1, 1, 2)).copy()
    flags = cv2.OPTFLOW_USE_INITIAL_FLOW
    fwd, st1, _ = cv2.calcOpticalFlowPyrLK(p8, c8, start, guess.copy(), winSize=win, maxLevel=levels,
                                           criteria=crit, flags=flags)
    back, st2, _ = cv2.calcOpticalFlowPyrLK(c8, p8, fwd, start.copy(), winSize=win, maxLevel=levels,
                                            criteria=crit, flags=flags)
    disp = (fwd - start).reshape(k, 2).astype(np.float64)
    fb = np.linalg.norm((back - start).reshape(k, 2), axis=1)
    texture = np.empty(k)
    residual = np.empty(k)
    for i in range(k):
        tx, ty = t[i, 0], t[i, 1]
        tmpl = prev[ty:ty + n, tx:tx + m]
        texture[i] = _structure_min_eig(tmpl)
        cx, cy = layout.centres[i] + disp[i]
        patch = cv2.getRectSubPix(curr, (m, n), (float(cx), float(cy)))
        residual[i] = float(np.sqrt(np.mean((patch - tmpl) ** 2)) / (tmpl.std() + 1e-6))
    rel = disp - init
    inside = ((rel[:, 0] >= -reach[:, 0]) & (rel[:, 0] <= reach[:, 1])
              & (rel[:, 1] >= -reach[:, 2]) & (rel[:, 1] <= reach[:, 3]))
    valid = ((st1.ravel() == 1) & (st2.ravel() == 1) & np.isfinite(disp).all(axis=1) & inside
             & (texture >= options.min_texture) & (residual <= options.max_residual)
             & (fb <= options.max_fb_error_px))
    return WindowTracks(disp, valid, texture, residual, fb)
