"""The global model with rotation: pan, tilt and roll of the camera as one image-velocity field.

A camera turning at angular velocity ``w = (w_x, w_y, w_z)`` (rad/s, camera axes: x right, y down, z
forward; ``docs/conventions.md``) moves the content seen at pixel p (measured from the centre c) at
the image velocity of :func:`rotation_flow` with ``r = (-f w_y, f w_x, w_z)``: the velocity at the
centre ``(r_x, r_y)`` (px/s; the translation model's velocity) and the roll rate ``r_r`` (rad/s),
with the lens's focal length f making pan and tilt flows grow off-centre (a pinhole's small-angle
rotation flow; f unknown: the narrow-angle limit, uniform pan and tilt).  Translation is the
special case ``r_r = 0`` with f unknown.

Correction (one interpolation): the content at the corrected pixel p at the anchor instant (row a)
moves at ``V(p)``; the row that reads it is ``y' = y + V_y(p) (y' - a) tau``, so with
``s = (y - a) tau / (1 - V_y(p) tau)`` the source pixel is ``p' = p + V(p) s``.  With a uniform V this
is :meth:`rsfix.rs.model.RollingShutterModel.affine` exactly; with roll, it neglects the change of
V along the path within half a readout (``|J_V| |V| s^2``: 0.01 px at 30 deg/s, 400 px from the
centre, a 1/60 s half readout).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from ..lens import Lens
from .scaler import exact_velocity

__all__ = ["rotation_flow", "RotationMotion", "RotationFit", "fit_rotation", "FocalEstimate", "window_rotation",
           "vote_at_centre",
           "TurningRows", "grid_maps", "MIN_ROLL_EFFECT_PX"]

#: A roll (and lens growth) that moves no pixel by more than this over half the readout is left to
#: the translation model (bit-identical to it, and its faster affine warp).
MIN_ROLL_EFFECT_PX = 0.05
#: The fewest agreeing windows a rotation is fitted to (12 equations for its four unknowns and the shear
#: test's fifth; five windows on one side of a real pair extrapolated its parallax into a wrong centre
#: velocity) ...
MIN_WINDOWS = 6
#: ... and the fewest the growth terms are fitted to as well.
MIN_WINDOWS_GROWTH = 8
#: Grid step of the source map, in output pixels (the map is smooth: linear interpolation between
#: grid points costs below 1e-3 px).
MAP_STEP_PX = 8


def rotation_flow(x: np.ndarray, y: np.ndarray, rotation, focal_px: float | None) -> tuple[np.ndarray, np.ndarray]:
    """The image flow of a camera rotation at pixels ``(x, y)`` measured from the centre.

    ``rotation = (r_x, r_y, r_r)``: the flow at the centre ``(r_x, r_y)`` (pan and tilt, in px
    per unit time) and the roll rate ``r_r``; with a focal length f the pan and tilt flows grow
    off-centre, ``u = r_x (1 + x^2/f^2) + r_y x y/f^2 + r_r y``,
    ``v = r_x x y/f^2 + r_y (1 + y^2/f^2) - r_r x`` (the small-angle rotation flow of a pinhole
    camera); ``focal_px=None`` is the limit of a narrow field of view (uniform pan and tilt).
    """
    g = 0.0 if focal_px is None else 1.0 / focal_px ** 2
    rx, ry, rr = rotation
    return rx * (1 + g * x * x) + ry * g * x * y + rr * y, rx * g * x * y + ry * (1 + g * y * y) - rr * x


@dataclass(frozen=True)
class RotationMotion:
    """One frame's rotation field and timing: the source map of the global model with roll.

    Attributes
    ----------
    velocity_px_s : (vx, vy)
        Content velocity at the frame's centre, px/s.
    roll_rad_s : float
        Roll rate ``r_r`` (:func:`rotation_flow`), rad/s; positive turns the content clockwise on screen
        (x right, y down).
    focal_px : float or None
        The lens's focal length in pixels (None: uniform pan and tilt).
    row_time_s, anchor_row : float
    centre : (cx, cy)
        Pixel about which the camera turns (the frame's centre).
    """

    velocity_px_s: tuple[float, float]
    roll_rad_s: float
    focal_px: float | None
    row_time_s: float
    anchor_row: float
    centre: tuple[float, float]
    lens: Lens | None = None
    rectilinear: bool = False

    def field(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image velocity (px/s) of the content at pixels ``(x, y)`` (of the pinhole, with a lens)."""
        vx, vy = self.velocity_px_s
        return rotation_flow(x - self.centre[0], y - self.centre[1], (vx, vy, self.roll_rad_s), self.focal_px)

    def source_points(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The input pixel each corrected pixel ``(x, y)`` is sampled from (module docstring).

        With a lens (``centre`` its principal point, ``focal_px`` its fx): the pixel is undistorted (unless
        the output is ``rectilinear``, the pinhole's geometry), moved in the pinhole's geometry, and
        distorted; the row that reads it is the distorted one (a fixed point, three steps)."""
        if self.lens is None:
            u, v = self.field(x, y)
            s = (y - self.anchor_row) * self.row_time_s / (1.0 - v * self.row_time_s)
            return x + u * s, y + v * s
        xu, yu = (x, y) if self.rectilinear else self.lens.undistort(x, y)
        u, v = self.field(xu, yu)
        qx, qy = self.lens.distort(xu, yu)
        for _ in range(3):
            s = (qy - self.anchor_row) * self.row_time_s
            qx, qy = self.lens.distort(xu + u * s, yu + v * s)
        return qx, qy

    def effect_px(self, cols: int, rows: int) -> float:
        """How far, at most, the roll and the lens's growth move a pixel beyond the translation model over
        half the readout (at the frame's corners); with a lens, infinite (its geometry always matters)."""
        if self.lens is not None:
            return float("inf")
        x = np.array([0.0, cols - 1.0, 0.0, cols - 1.0])
        y = np.array([0.0, 0.0, rows - 1.0, rows - 1.0])
        u, v = self.field(x, y)
        vx, vy = self.velocity_px_s
        return float(np.max(np.hypot(u - vx, v - vy)) * 0.5 * rows * self.row_time_s)

    def matters(self, cols: int, rows: int) -> bool:
        """The rotation field corrects the frame rather than the translation's affine (:data:`MIN_ROLL_EFFECT_PX`)."""
        return self.effect_px(cols, rows) >= MIN_ROLL_EFFECT_PX

    def plane_maps(self, shape: tuple[int, int], subsampling=(1, 1), framing=None) -> tuple[np.ndarray, np.ndarray]:
        """``(map_x, map_y)`` float32 for a plane of ``shape`` with ``subsampling`` (sx, sy) of the luma grid;
        ``framing`` (3 x 3: output pixel -> corrected image) applied first; as
        :meth:`rsfix.rs.model.RowMap.plane_maps`."""
        return grid_maps(self.source_points, shape, subsampling, framing)


@dataclass(frozen=True)
class TurningRows:
    """A sub-frame path with roll (:mod:`rsfix.video.jello`): ``moved(y) -> (D_x, D_y, theta)`` is how far the
    content moved, and turned about ``centre``, between the anchor's instant and row y's.  The content at
    the corrected pixel p is read at the row y' with ``y' = p_y + D_y(y') - theta(y') (p_x - c_x)``, at
    ``x' = p_x + D_x(y') + theta(y') (p_y - c_y)`` (a fixed point per pixel); :class:`rsfix.rs.model.RowMap`
    is the case theta = 0."""

    moved: Callable
    centre: tuple[float, float]

    def source_points(self, x: np.ndarray, y: np.ndarray, iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
        ox, oy = x - self.centre[0], y - self.centre[1]
        row = y
        for _ in range(iterations):
            dx, dy, th = self.moved(row)
            row = y + dy - th * ox
        return x + dx + th * oy, row

    def plane_maps(self, shape: tuple[int, int], subsampling=(1, 1), framing=None) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`RotationMotion.plane_maps`."""
        return grid_maps(self.source_points, shape, subsampling, framing)


def grid_maps(source_points, shape: tuple[int, int], subsampling=(1, 1), framing=None,
              step: int = MAP_STEP_PX) -> tuple[np.ndarray, np.ndarray]:
    """The source map of a smooth ``source_points(x, y)`` (luma-grid pixels) for a plane of ``shape`` with
    ``subsampling`` (sx, sy), ``framing`` (3 x 3) applied first: computed every ``step`` output pixels
    (:data:`MAP_STEP_PX`) and interpolated."""
    h, w = shape
    sx, sy = subsampling
    f = np.eye(3) if framing is None else np.asarray(framing, np.float64)
    n = int(np.ceil((w - 1) / step)) + 1, int(np.ceil((h - 1) / step)) + 1
    gx, gy = np.arange(n[0]) * float(step), np.arange(n[1]) * float(step)  # to the edges, or past
    xx, yy = np.meshgrid(gx * sx + (sx - 1) / 2, gy * sy + (sy - 1) / 2)  # luma-grid positions
    px = f[0, 0] * xx + f[0, 1] * yy + f[0, 2]
    py = f[1, 0] * xx + f[1, 1] * yy + f[1, 2]
    qx, qy = source_points(px, py)
    # the plane's own coordinates, interpolated linearly (exact for the identity part: only the smooth rest is
    # approximated); one single-channel scaling warp each (25 times faster than one two-channel warp)
    return _upsample((qx - (sx - 1) / 2) / sx, w, h, step), _upsample((qy - (sy - 1) / 2) / sy, w, h, step)


def _upsample(grid: np.ndarray, w: int, h: int, step: int = MAP_STEP_PX) -> np.ndarray:
    """Bilinear interpolation of values on every ``step``-th pixel (from 0) to every pixel of a ``h`` x ``w``
    plane (float32)."""
    scale = np.float32([[1.0 / step, 0.0, 0.0], [0.0, 1.0 / step, 0.0]])
    return cv2.warpAffine(np.ascontiguousarray(grid, np.float32), scale, (w, h),
                          flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)


@dataclass(frozen=True)
class RotationFit:
    """:func:`fit_rotation`'s result: ``rotation`` ``(r_x, r_y, r_r)``, the lens's growth terms ``(a, b)`` (the
    flow's ``a x^2 + b x y``, ``a x y + b y^2``; ``(r_x, r_y) / f^2`` for a pinhole; zero unless fitted:
    ``growth_fitted``) and the RMS residual (px/s)."""

    rotation: tuple[float, float, float]
    growth: tuple[float, float]
    residual: float
    expansion: float = 0.0
    focal_px: float | None = None
    sheared: bool = False
    growth_fitted: bool = False

    def at(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """The fitted field (px/s) at pixels ``(x, y)`` measured from the centre, expansion included."""
        u, v = rotation_flow(x, y, self.rotation, self.focal_px)
        (a, b), e = self.growth, self.expansion
        return u + e * x + a * x * x + b * x * y, v + e * y + a * x * y + b * y * y


def fit_rotation(centres: np.ndarray, velocities: np.ndarray, centre, focal_px: float | None = None, *,
                 growth: bool = False, reach_s: float = 1 / 60) -> RotationFit | None:
    """Least-squares rotation of the windows' velocities.

    The windows' velocities (N, 2) at ``centres`` (N, 2) are fitted with :func:`rotation_flow` about
    ``centre`` (with ``focal_px``, or, with ``growth``, free growth terms from which a focal length can be
    estimated: :class:`FocalEstimate`), plus a nuisance expansion (a camera moving along its axis).  The
    roll (and the growth) is zero where the velocities' gradient is not a rotation's (:func:`_sheared`;
    ``reach_s``: half the readout, over which a gradient moves rows).  Fewer than four windows, or
    windows too close together to see a roll: None.
    """
    p = np.asarray(centres, np.float64) - np.asarray(centre, np.float64)
    v = np.asarray(velocities, np.float64)
    keep = np.isfinite(v).all(axis=1)
    p, v = _trimmed(p[keep], v[keep], focal_px)
    x, y = p[:, 0], p[:, 1]
    if len(p) < 4 or np.ptp(x) + np.ptp(y) < 8:
        return None
    free = growth and focal_px is None and len(p) >= MIN_WINDOWS_GROWTH
    a = _design(x, y, focal_px, free).reshape(-1, 6 if free else 4)
    b = v.reshape(-1)
    sheared = _sheared(a, b, np.hypot(np.abs(x).max(), np.abs(y).max()) * reach_s, np.column_stack([y, x]).ravel())
    if sheared:
        a = a[:, :4].copy()
        a[:, 2] = 0.0  # not a roll: pan, tilt and expansion are still fitted; no roll, no growth
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    if not sheared:
        sigma = np.sqrt(np.sum((a @ sol - b) ** 2) / max(1, len(b) - a.shape[1]) * np.linalg.pinv(a.T @ a)[2, 2])
        if abs(sol[2]) < MIN_ROLL_SIGMA * sigma:
            a = a.copy()
            a[:, 2] = 0.0  # a roll the windows cannot tell from their noise: zero (the growth stays)
            sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    rms = float(np.sqrt(np.mean((a @ sol - b) ** 2)))
    free = free and not sheared
    return RotationFit((float(sol[0]), float(sol[1]), float(sol[2])),
                       (float(sol[4]), float(sol[5])) if free else (0.0, 0.0), rms, float(sol[3]), focal_px,
                       sheared, free)


def _design(x: np.ndarray, y: np.ndarray, focal_px: float | None, growth: bool) -> np.ndarray:
    """The fit's columns at windows ``(x, y)`` (from the centre), shape (N, 2, k): the rotation flow's three
    (:func:`rotation_flow`), the expansion, and with ``growth`` the two growth terms."""
    cols = [rotation_flow(x, y, r, focal_px) for r in np.eye(3)] + [(x, y)]
    if growth:
        cols += [(x * x, x * y), (x * y, y * y)]
    return np.stack([np.stack(c, axis=1) for c in cols], axis=2)


def _trimmed(p: np.ndarray, v: np.ndarray, focal_px: float | None, rounds: int = 2):
    """The windows without the one whose leaving out shrinks the fit's RMS residual (rotation and expansion) to
    :data:`TRIM_FACTOR` of it or less, up to ``rounds`` times, keeping at least six: the consensus group's
    tolerance (2-3 px) lets in a window whose match failed, and one of seven bent a 30 deg/s roll to 23."""
    for _ in range(rounds):
        n = len(p)
        if n <= 6:
            break
        without, full = _left_out_rms(_design(p[:, 0], p[:, 1], focal_px, False), v)
        worst = int(np.argmin(without))
        if without[worst] > TRIM_FACTOR * full:
            break
        p, v = np.delete(p, worst, axis=0), np.delete(v, worst, axis=0)
    return p, v


def _left_out_rms(a: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
    """The RMS residual of the least-squares fit of columns ``a`` (N, 2, k) to ``v`` (N, 2) without each window in
    turn (N,), and with all: from one fit, each window's two rows left out in closed form (the residual sum less
    ``e_i^T (I - H_ii)^-1 e_i``, ``H_ii`` its 2 x 2 block of the hat matrix)."""
    n, k = len(v), a.shape[2]
    aa, bb = a.reshape(-1, k), v.reshape(-1)
    inv = np.linalg.pinv(aa.T @ aa)
    e = (bb - aa @ (inv @ (aa.T @ bb))).reshape(n, 2)
    h = np.einsum("nik,kl,njl->nij", a, inv, a)  # the hat matrix's 2 x 2 blocks
    m = np.eye(2) - h
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    safe = np.abs(det) > 1e-9
    det = np.where(safe, det, 1.0)
    quad = (m[:, 1, 1] * e[:, 0] ** 2 - (m[:, 0, 1] + m[:, 1, 0]) * e[:, 0] * e[:, 1] + m[:, 0, 0] * e[:, 1] ** 2) / det
    rss = float(np.sum(e * e))
    left = np.where(safe, np.maximum(rss - quad, 0.0), rss)  # a window the fit cannot do without: kept
    return np.sqrt(left / (2 * (n - 1))), float(np.sqrt(rss / (2 * n)))


#: A window is left out of the rotation's fit when the fit without it leaves at most this share of the residual.
TRIM_FACTOR = 0.5


def _sheared(a: np.ndarray, b: np.ndarray, reach: float, shear_column: np.ndarray) -> bool:
    """The velocities' gradient is not a rotation's: fitted beside the model (columns ``a``, the roll third),
    a shear ``u = c y, v = c x`` moves the windows' farthest corner by more than :data:`MIN_ROLL_EFFECT_PX`
    over ``reach`` (that distance times half the readout) and exceeds :data:`MAX_SHEAR` times the roll
    (content speeding up while the rows are read makes ``du/dy`` alone; a moving object or parallax,
    gradients of any kind)."""
    sol, *_ = np.linalg.lstsq(np.column_stack([a, shear_column]), b, rcond=None)
    shear, roll = abs(sol[-1]), abs(sol[2])
    return bool(shear * reach > MIN_ROLL_EFFECT_PX and shear > MAX_SHEAR * roll)


#: A roll counts when it is at least this many standard errors of the fit (else it is zero, as a shear's).
MIN_ROLL_SIGMA = 3.0
#: How large an affine shear may be beside a roll for the gradient to count as a rotation.
MAX_SHEAR = 0.5


def window_rotation(est, dt_s: float, row_time_s: float, size: tuple[int, int], focal_px: float | None = None,
                    lens: Lens | None = None) -> tuple[RotationFit, np.ndarray] | None:
    """The :class:`RotationFit` of the velocities of a pair's agreeing windows (a
    :class:`~rsfix.motion.detector.MotionEstimate`, over ``dt_s``), about the centre of a frame of ``size``
    (cols, rows), growth terms free without ``focal_px``; with a ``lens``, in its pinhole's geometry about
    its principal point, with its fx.  And what it adds to the pair's vote to give the velocity at the
    centre (px/s: the field's value there less its median over the windows PMVselect kept, where the vote
    holds).  None when the windows cannot show one."""
    if int(est.valid.sum()) < MIN_WINDOWS:
        return None
    centres = est.windows[:, :2] + (est.windows[:, 2:4] - 1) / 2.0
    d = np.asarray(est.local_px, np.float64)
    if lens is None:
        centre, pts, moved = np.array([(size[0] - 1) / 2.0, (size[1] - 1) / 2.0]), centres, centres + d
    else:
        centre, focal_px = np.array([lens.cx, lens.cy]), lens.fx
        pts = np.column_stack(lens.undistort(centres[:, 0], centres[:, 1]))
        moved = np.column_stack(lens.undistort(centres[:, 0] + d[:, 0], centres[:, 1] + d[:, 1]))
    # the interval between the two sightings is the distorted rows' (the sensor's); the exact scaler's, with the
    # lens's displacement above it (rsfix.rs.scaler.exact_velocity): no window whose interval is not positive
    interval = dt_s + d[:, 1] * row_time_s
    use = est.valid & (interval > 0)
    if int(use.sum()) < MIN_WINDOWS:
        return None
    v = (moved - pts)[use] / interval[use, None]
    fit = fit_rotation(pts[use], v, centre, focal_px, growth=focal_px is None,
                       reach_s=0.5 * size[1] * row_time_s)
    if fit is None:
        return None
    voters = est.voted if est.voted is not None and est.voted.any() else est.valid
    q = pts[voters] - centre
    u, w = fit.at(q[:, 0], q[:, 1])
    if lens is not None:  # the field as the image sees it at the voters (the lens's Jacobian)
        eps = 1e-3
        a = np.column_stack(lens.distort(pts[voters, 0], pts[voters, 1]))
        b = np.column_stack(lens.distort(pts[voters, 0] + u * eps, pts[voters, 1] + w * eps))
        u, w = (b[:, 0] - a[:, 0]) / eps, (b[:, 1] - a[:, 1]) / eps
    # the field at the centre, moved by the voters' median residual from it: the vote holds where the field's value
    # over the voters does (not the field's median over them: a wide lens's voters near the centre and near the
    # edges move at twice apart, and the two medians fell on different windows, 6 px/s from each other)
    o = fit.at(np.array(0.0), np.array(0.0))
    measured = d[voters] / (dt_s + d[voters, 1:2] * row_time_s)
    ok = np.isfinite(measured).all(axis=1) & (interval[voters] > 0)
    resid = np.median(measured[ok] - np.column_stack([u, w])[ok], axis=0) if ok.any() else np.zeros(2)
    vote = exact_velocity(est.global_px, dt_s, row_time_s)
    return fit, np.array([float(o[0] + resid[0] - vote[0]), float(o[1] + resid[1] - vote[1])])


def vote_at_centre(est, vote_px_s, size: tuple[int, int], focal_px: float) -> np.ndarray:
    """The velocity at the centre (px/s) of the pinhole's pan and tilt field (no roll) whose mean over the windows
    that voted (a :class:`~rsfix.motion.detector.MotionEstimate`'s) is their vote ``vote_px_s``, about the centre of
    a frame of ``size`` (cols, rows): where the windows are too few to fit a rotation, the vote moved to the centre
    by the lens's growth alone; with no window (the whole frame measured), the vote itself."""
    voters = est.voted if est.voted is not None and est.voted.any() else est.valid
    if not voters.any():  # measured over the whole frame's middle (motion.whole), about its centre: the vote
        return np.asarray(vote_px_s, np.float64)
    c = est.windows[voters, :2] + (est.windows[voters, 2:4] - 1) / 2.0
    x, y = c[:, 0] - (size[0] - 1) / 2.0, c[:, 1] - (size[1] - 1) / 2.0
    g = 1.0 / focal_px ** 2
    m = np.array([[np.mean(1 + g * x * x), np.mean(g * x * y)], [np.mean(g * x * y), np.mean(1 + g * y * y)]])
    return np.linalg.solve(m, np.asarray(vote_px_s, np.float64))


class FocalEstimate:
    """The lens's focal length from the growth of pan and tilt flows off-centre, over many pairs.

    Each pair's :class:`RotationFit` (with ``growth``) gives ``(a, b) = (r_x, r_y) g``, ``g = 1 / f^2``; ``g`` is
    their least-squares fit over the pairs so far (pairs whose fit had no growth terms free say nothing of it).  It
    is known (:attr:`focal_px`) once the pans add up to :data:`MIN_PAN_PX`, or, on fewer or smaller pans (a short
    clip, a wide lens: small pans in pixels), once ``g`` stands clear of zero by the pairs' own scatter: a one-sided
    test at 0.5 % (Student's t over the effective pair count less one, at least :data:`MIN_FOCAL_SIGMA` standard
    errors; :data:`MIN_FOCAL_PAIRS` pairs or more); and ``g`` gives a field of view from 20 to 150 degrees over
    ``width``; otherwise None (a camera that translates, or too little pan to tell).
    """

    def __init__(self, width: int) -> None:
        self.width = float(width)
        self.num = 0.0
        self.den = 0.0
        self._pairs: list[tuple[float, float]] = []  # each pair's own g and its weight

    def add(self, fit: RotationFit | None, dt_s: float) -> None:
        if fit is None or fit.sheared or not fit.growth_fitted:
            return
        (rx, ry, _), (a, b) = fit.rotation, fit.growth
        w = (rx * rx + ry * ry) * dt_s * dt_s
        self.num += (a * rx + b * ry) * dt_s * dt_s
        self.den += w
        if w > 0:
            self._pairs.append(((a * rx + b * ry) / (rx * rx + ry * ry), w))

    def _significant(self) -> bool:
        """``g`` stands clear of zero by the pairs' scatter about it (weighted, over the effective pair count)."""
        if len(self._pairs) < MIN_FOCAL_PAIRS or self.den <= 0:
            return False
        g_i, w = (np.array(v) for v in zip(*self._pairs))
        g = self.num / self.den
        n_eff = w.sum() ** 2 / (w * w).sum()
        var = float(np.sum(w * (g_i - g) ** 2) / w.sum()) / max(n_eff - 1.0, 1.0)
        dof = n_eff - 1.0
        if dof < 1.0:
            return False
        critical = max(MIN_FOCAL_SIGMA, float(np.interp(dof, np.arange(1, len(T_995) + 1), T_995, right=0.0)))
        return bool(g > critical * np.sqrt(var))

    @property
    def focal_px(self) -> float | None:
        if self.num <= 0 or not (self.den >= MIN_PAN_PX ** 2 or self._significant()):
            return None
        f = 1.0 / np.sqrt(self.num / self.den)
        fov = 2 * np.degrees(np.arctan(self.width / 2 / f))
        return float(f) if 20.0 <= fov <= 150.0 else None


#: A focal length from fewer pans than :data:`MIN_PAN_PX` needs its growth this many standard errors above zero at
#: least (Student's one-sided 0.5 % point over 5 degrees of freedom, 6 pairs, is 4.03) ...
MIN_FOCAL_SIGMA = 4.0
#: ... and over fewer pairs, Student's one-sided 0.5 % point for 1-5 degrees of freedom (the same test's level: a
#: wide lens's growth stands 8-10 standard errors clear in each pair, known from the third pair on) ...
T_995 = (63.657, 9.925, 5.841, 4.604, 4.032)
#: ... over at least this many pairs.
MIN_FOCAL_PAIRS = 3
#: The pans (px per pair, added in quadrature) a focal length is estimated from.
MIN_PAN_PX = 8.0
