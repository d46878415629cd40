"""Homography mixtures (Grundmann et al., ICCP 2012): frame-to-frame motion as one homography per block of rows.

Model.  Between frame A (the frame being corrected) and a neighbour B, a point at row y of A moves by the
mixture ``H(y) = sum_k w_k(y) H_k``: K homographies, one per horizontal block of rows, blended by Gaussian
weights of the row's distance to the blocks' centres (normalised to sum to one).  As in the paper's reduced
model (and Google's open code, MediaPipe's ``MixtureHomography``, ``SKEW_ROTATION_MIXTURE``), the
perspective part and the remaining affine terms are shared; ``mode`` says which vary per block: the
translation (``"translation"``), translation with skew and rotation (``"skew_rotation"``, default) or the
whole affine part (``"affine"``).  With a shared perspective row the blend of the blocks is exactly the blend
of where they map a point (one denominator).  The blocks are fitted jointly to feature matches by one linear
least squares (the DLT's equations with the denominator multiplied out, in coordinates centred on the
frame and scaled by half its larger side), with the regulariser ``lambda sum_k |theta_k - theta_k+1|^2`` on
the per-block parameters, after a RANSAC homography removes gross outliers, and Cauchy-weighted IRLS
(:func:`fit_mixture`).

Correction (:func:`mixture_maps`; our reading, ``docs/mixtures.md``).  Each block's motion to a neighbour
``j`` frames away (j = +-1) is a velocity ``v_k(p) = d_k(p) / (j + d_k,y(p) tau)`` in px per frame period
(``d_k = H_k p - p``; the interval between the two sightings is ``j`` periods plus the rows the point moved,
``docs/conventions.md``); both neighbours' are averaged where there are two.  The content at the corrected
pixel p (the anchor row's instant) is read at row y' where
``p' = p + tau sum_k C_k(y') v_k``, ``C_k(y') = integral from a to y' of w_k(r) dr``: the mixture's
velocity of each row integrated from the anchor's row to the reading row (the row time ``tau`` in frame
periods, ``readout_fraction / H``; a fixed point per pixel, one interpolation).  A steady motion gives every
block the same velocity and this is the global model's affine; a motion that changes within the frame
(jello) gives each row its own.  Nothing in the mixture measures the readout: "calibration-free" means
``readout_fraction = 1`` (the readout fills the frame period) unless one is given.

Conventions (axes, pixel centres, the sign of a displacement, the anchor row): ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .._blas import one_blas_thread
from ..errors import InputError
from ..image.luma import luma_u8
from ..image.sampling import remap_image
from ..motion.coarse import coarse_displacement
from ..rs.rotation import grid_maps

__all__ = ["HomographyMixture", "MixtureFit", "MODES", "track_points", "fit_mixture", "mixture_between",
           "mixture_maps", "correct_with_mixtures", "mixture_band_data"]

#: Which of the affine parameters ``(a, b, c, d, tx, ty)`` (``x' = (1+a) x + b y + tx``,
#: ``y' = c x + (1+d) y + ty``, before the shared perspective) each mode lets vary per block.
MODES = {"translation": (4, 5), "skew_rotation": (1, 2, 4, 5), "affine": (0, 1, 2, 3, 4, 5)}
#: Blocks of rows (the paper's 10).
BLOCKS = 10
#: Gaussian weights' standard deviation, as a share of the frame's height (one block for 10 blocks).
SIGMA_ROWS = 0.1
#: Regulariser ``lambda`` between neighbouring blocks, per match (normalised units).
REGULARIZER = 0.05
#: The Cauchy weights' scale in IRLS, px.
IRLS_SCALE_PX = 1.0
#: IRLS rounds.
IRLS_ROUNDS = 6


def _row_weights(y: np.ndarray, rows: int, blocks: int, sigma_rows: float) -> np.ndarray:
    """Normalised Gaussian weights (N, K) of rows ``y`` over ``blocks`` evenly spaced block centres."""
    centres = (np.arange(blocks) + 0.5) * rows / blocks - 0.5
    s = sigma_rows * rows
    w = np.exp(-0.5 * ((np.asarray(y, np.float64)[..., None] - centres) / s) ** 2)
    return w / np.maximum(w.sum(axis=-1, keepdims=True), 1e-300)


@dataclass(frozen=True)
class HomographyMixture:
    """K homographies ``(K, 3, 3)`` in pixels, one per block of the ``rows`` rows of the frame whose rows index
    them (module docstring): a point p at row y goes to ``H(y) p``, ``H(y) = sum_k w_k(y) H_k``."""

    homographies: np.ndarray
    rows: int
    sigma_rows: float = SIGMA_ROWS

    @property
    def blocks(self) -> int:
        return len(self.homographies)

    def weights(self, y) -> np.ndarray:
        """The blocks' weights ``(..., K)`` at rows ``y``."""
        return _row_weights(y, self.rows, self.blocks, self.sigma_rows)

    def block_points(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Where each block's homography maps points ``(x, y)``: two arrays of shape ``x.shape + (K,)``."""
        x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
        h = self.homographies
        p = np.stack([x, y, np.ones_like(x)], axis=-1)
        q = np.einsum("kij,...j->...ki", h, p)
        return q[..., 0] / q[..., 2], q[..., 1] / q[..., 2]

    def apply(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Where the mixture maps points ``(x, y)`` (the blocks' points blended by the row's weights)."""
        qx, qy = self.block_points(x, y)
        w = self.weights(y)
        return (qx * w).sum(axis=-1), (qy * w).sum(axis=-1)

    def displacement(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """The mixture's displacement ``H(y) p - p`` at points ``(x, y)``."""
        qx, qy = self.apply(x, y)
        return qx - np.asarray(x, np.float64), qy - np.asarray(y, np.float64)


@dataclass(frozen=True)
class MixtureFit:
    """:func:`fit_mixture`'s result: the mixture (None when the matches cannot give one: ``reason``), the matches
    used, and their RMS residual (px) and count."""

    mixture: HomographyMixture | None
    residual_px: float = float("nan")
    matches: int = 0
    reason: str = ""

    def __bool__(self) -> bool:
        return self.mixture is not None


def track_points(frame_a: np.ndarray, frame_b: np.ndarray, *, blocks: int = BLOCKS, per_block: int = 60,
                 fb_max_px: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Feature matches from ``frame_a`` to ``frame_b``: corners (``cv2.goodFeaturesToTrack``, ``per_block`` in
    each block of rows, so every block has matches) tracked by pyramidal Lucas-Kanade from the frames'
    dominant translation (phase correlation) and kept where tracking back lands within ``fb_max_px``.
    Returns points ``(N, 2)`` in A and their matches ``(N, 2)`` in B."""
    a, b = luma_u8(frame_a), luma_u8(frame_b)
    h, w = a.shape
    pts = []
    for k in range(blocks):
        mask = np.zeros_like(a)
        mask[int(k * h / blocks):int((k + 1) * h / blocks), :] = 255
        c = cv2.goodFeaturesToTrack(a, per_block, 0.01, max(4.0, w / 80.0), mask=mask, blockSize=7)
        if c is not None:
            pts.append(c.reshape(-1, 2))
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 2))
    p0 = np.concatenate(pts).astype(np.float32)
    shift = np.float32(coarse_displacement(a, b).displacement_px)
    lk = dict(winSize=(21, 21), maxLevel=4, criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
    p1, ok1, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, p0 + shift, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
    back, ok2, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, p0.copy(), flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
    good = (ok1.ravel() == 1) & (ok2.ravel() == 1) & (np.hypot(*(back - p0).T) < fb_max_px)
    good &= (p1[:, 0] >= 0) & (p1[:, 0] <= w - 1) & (p1[:, 1] >= 0) & (p1[:, 1] <= h - 1)
    return p0[good].astype(np.float64), p1[good].astype(np.float64)


def _design(pa: np.ndarray, pb: np.ndarray, wts: np.ndarray, per_block: tuple[int, ...]):
    """Rows of the linear system in normalised coordinates: unknowns are the shared affine parameters (those not
    in ``per_block``), ``h1, h2`` and then each block's ``per_block`` parameters; right side ``p_b - p_a``."""
    x, y = pa[:, 0], pa[:, 1]
    xb, yb = pb[:, 0], pb[:, 1]
    n, k = wts.shape
    zero, one = np.zeros(n), np.ones(n)
    # d(residual)/d(param) for x' and y' equations, params (a, b, c, d, tx, ty)
    cols_x = [x, y, zero, zero, one, zero]
    cols_y = [zero, zero, x, y, zero, one]
    shared = [i for i in range(6) if i not in per_block]
    ax = [cols_x[i] for i in shared] + [-x * xb, -y * xb]
    ay = [cols_y[i] for i in shared] + [-x * yb, -y * yb]
    for i in per_block:
        ax += list((cols_x[i][:, None] * wts).T)
        ay += list((cols_y[i][:, None] * wts).T)
    a = np.concatenate([np.column_stack(ax), np.column_stack(ay)])
    rhs = np.concatenate([xb - x, yb - y])
    return a, rhs, len(shared) + 2


def _to_homographies(sol: np.ndarray, per_block: tuple[int, ...], n_shared: int, blocks: int,
                     scale: float, centre: np.ndarray) -> np.ndarray:
    """The solution vector as ``(K, 3, 3)`` homographies in pixels."""
    shared = [i for i in range(6) if i not in per_block]
    base = np.zeros(6)
    base[shared] = sol[:len(shared)]
    h1, h2 = sol[len(shared)], sol[len(shared) + 1]
    per = sol[n_shared:].reshape(len(per_block), blocks)
    t = np.array([[1 / scale, 0, -centre[0] / scale], [0, 1 / scale, -centre[1] / scale], [0, 0, 1]])
    out = np.empty((blocks, 3, 3))
    for k in range(blocks):
        p = base.copy()
        p[list(per_block)] = per[:, k]
        hn = np.array([[1 + p[0], p[1], p[4]], [p[2], 1 + p[3], p[5]], [h1, h2, 1.0]])
        out[k] = np.linalg.inv(t) @ hn @ t
    return out


def fit_mixture(points_a: np.ndarray, points_b: np.ndarray, shape: tuple[int, int], *, blocks: int = BLOCKS,
                mode: str = "skew_rotation", regularizer: float = REGULARIZER, sigma_rows: float = SIGMA_ROWS,
                ransac_px: float | None = None) -> MixtureFit:
    """The homography mixture from frame A to frame B of ``shape`` ``(H, W)`` from matches ``points_a`` (N, 2) in A
    and ``points_b`` in B (module docstring).

    ``ransac_px``: the RANSAC homography's inlier distance that removes gross outliers first (default 1.5 % of
    the frame's larger side: a rolling shutter's wobble bends a single homography by a few px).  Then
    :data:`IRLS_ROUNDS` rounds of least squares with Cauchy weights of scale :data:`IRLS_SCALE_PX`.  Fewer than
    ``8 + 2 * blocks`` inliers: no mixture (a falsy result with the reason)."""
    if mode not in MODES:
        raise InputError(f"mixture mode {mode!r}: choose one of {', '.join(MODES)}")
    h, w = shape
    pa, pb = np.asarray(points_a, np.float64).reshape(-1, 2), np.asarray(points_b, np.float64).reshape(-1, 2)
    if len(pa) < 8 + 2 * blocks:
        return MixtureFit(None, matches=len(pa), reason=f"{len(pa)} matches: too few for {blocks} blocks")
    thr = 0.015 * max(h, w) if ransac_px is None else float(ransac_px)
    _, inl = cv2.findHomography(pa, pb, cv2.RANSAC, thr, maxIters=2000, confidence=0.999)
    keep = np.ones(len(pa), bool) if inl is None else inl.ravel().astype(bool)
    pa, pb = pa[keep], pb[keep]
    if len(pa) < 8 + 2 * blocks:
        return MixtureFit(None, matches=len(pa), reason=f"{len(pa)} inliers: too few for {blocks} blocks")
    centre = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    scale = max(h, w) / 2.0
    na, nb = (pa - centre) / scale, (pb - centre) / scale
    per_block = MODES[mode]
    a, rhs, n_shared = _design(na, nb, _row_weights(pa[:, 1], h, blocks, sigma_rows), per_block)
    # the regulariser: sqrt(lambda N) (theta_k - theta_k+1) = 0 for each per-block parameter
    d = np.diff(np.eye(blocks), axis=0)
    reg = np.zeros((len(per_block) * (blocks - 1), a.shape[1]))
    for i in range(len(per_block)):
        reg[i * (blocks - 1):(i + 1) * (blocks - 1), n_shared + i * blocks:n_shared + (i + 1) * blocks] = d
    reg *= np.sqrt(regularizer * len(pa))
    n = len(pa)
    wt = np.ones(n)
    with one_blas_thread():  # small solves: BLAS threads only wait for a core (rsfix._blas)
        for _ in range(IRLS_ROUNDS):
            sw = np.sqrt(np.concatenate([wt, wt]))
            sol = np.linalg.lstsq(np.vstack([a * sw[:, None], reg]), np.concatenate([rhs * sw, np.zeros(len(reg))]),
                                  rcond=None)[0]
            r = (a @ sol - rhs) * scale
            res = np.hypot(r[:n], r[n:])
            wt = 1.0 / (1.0 + (res / IRLS_SCALE_PX) ** 2)
    mix = HomographyMixture(_to_homographies(sol, per_block, n_shared, blocks, scale, centre), h, sigma_rows)
    qx, qy = mix.apply(pa[:, 0], pa[:, 1])
    err = np.hypot(qx - pb[:, 0], qy - pb[:, 1])
    return MixtureFit(mix, float(np.sqrt(np.mean(np.minimum(err, 3 * IRLS_SCALE_PX) ** 2))), n)


def mixture_between(frame_a: np.ndarray, frame_b: np.ndarray, **kw) -> MixtureFit:
    """:func:`fit_mixture` of :func:`track_points`' matches from ``frame_a`` to ``frame_b`` (keywords: the fit's)."""
    pa, pb = track_points(frame_a, frame_b, blocks=kw.get("blocks", BLOCKS))
    return fit_mixture(pa, pb, frame_a.shape[:2], **kw)


def _cumulative_weights(mix: HomographyMixture, anchor_row: float, margin: int):
    """``C_k(y) = integral from the anchor to y of w_k(r) dr`` on every row from ``-margin`` to ``rows + margin``
    (trapezoids), for interpolation: ``(rows_grid, table (R, K))``."""
    r = np.arange(-margin, mix.rows + margin, 0.5)
    wts = mix.weights(r)
    c = np.concatenate([np.zeros((1, mix.blocks)), np.cumsum(0.5 * (wts[1:] + wts[:-1]) * 0.5, axis=0)])
    c -= np.array([np.interp(anchor_row, r, c[:, k]) for k in range(mix.blocks)])
    return r, c


def mixture_maps(mixtures, shape: tuple[int, int], readout_fraction: float = 1.0, anchor_row: float | None = None,
                 *, iterations: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """The source map ``(map_x, map_y)`` (float32) that corrects a frame of ``shape`` ``(H, W)`` with its
    mixtures to its neighbours, ``mixtures``: ``(HomographyMixture, j)`` with ``j = +1`` (to the next frame)
    or ``-1`` (to the previous), the mixtures indexed by this frame's rows (module docstring).

    ``readout_fraction``: readout time over frame period (1.0, "calibration-free": the readout fills the
    period); ``anchor_row``: default the middle row."""
    h, w = shape
    mixtures = [(m, int(j)) for m, j in mixtures]
    if not mixtures or any(j not in (-1, 1) for _, j in mixtures):
        raise InputError("give at least one mixture, each to the next (+1) or the previous (-1) frame")
    first = mixtures[0][0]
    if any((m.rows, m.blocks, m.sigma_rows) != (h, first.blocks, first.sigma_rows) for m, _ in mixtures):
        raise InputError(f"the mixtures must index the {h} rows of the frame, with the same blocks and weights")
    a = (h - 1) / 2.0 if anchor_row is None else float(anchor_row)
    tau = float(readout_fraction) / h  # frame periods per row
    rows_grid, table = _cumulative_weights(first, a, h)

    def source_points(x, y):
        qx, qy = x.copy(), y.copy()
        for _ in range(iterations):
            mx, my = 0.5 * (x + qx), 0.5 * (y + qy)  # velocities at the path's middle
            vx = vy = 0.0
            for mix, j in mixtures:
                bx, by = mix.block_points(mx, my)
                dx, dy = bx - mx[..., None], by - my[..., None]
                dt = j + dy * tau
                vx, vy = vx + dx / dt / len(mixtures), vy + dy / dt / len(mixtures)
            yr = np.clip(qy, rows_grid[0], rows_grid[-1])
            c = np.stack([np.interp(yr, rows_grid, table[:, k]) for k in range(table.shape[1])], axis=-1)
            qx, qy = x + tau * (c * vx).sum(-1), y + tau * (c * vy).sum(-1)
        return qx, qy

    return grid_maps(source_points, (h, w))


def correct_with_mixtures(frame: np.ndarray, mixtures, readout_fraction: float = 1.0,
                          anchor_row: float | None = None, *, interp: str = "linear",
                          border: str = "replicate") -> np.ndarray:
    """``frame`` corrected by :func:`mixture_maps` (one inverse-mapped interpolation)."""
    mx, my = mixture_maps(mixtures, frame.shape[:2], readout_fraction, anchor_row)
    return remap_image(frame, mx, my, interp=interp, border=border)


def mixture_band_data(mixtures, times_s, width: int, bands: int = 8) -> np.ndarray:
    """The forward mixtures of consecutive frames (``mixtures[k]``: frame k to k+1, or None) as the rows
    ``(row, start, end, dx, dy, roll, lever_y)`` :func:`rsfix.readout.estimate.readout_from_bands` takes: each band
    centre's displacement at the centre column and the roll its dy shows across +-0.3 of the width (the
    readout check: the row time at which one smooth path explains every band)."""
    out = []
    for k, mix in enumerate(mixtures):
        if mix is None:
            continue
        h = mix.rows
        rows = (np.arange(bands) + 0.5) * h / bands - 0.5
        cx, arm = (width - 1) / 2.0, 0.3 * width
        dx, dy = mix.displacement(np.full(bands, cx), rows)
        _, dl = mix.displacement(np.full(bands, cx - arm), rows)
        _, dr = mix.displacement(np.full(bands, cx + arm), rows)
        roll = -(dr - dl) / (2 * arm)
        for i in range(bands):
            out.append((rows[i], times_s[k], times_s[k + 1], dx[i], dy[i], roll[i], rows[i] - (h - 1) / 2.0))
    return np.array(out, np.float64).reshape(-1, 7)
