"""Synchronising a gyroscope with the footage: the clock offset, the IMU's axes, its bias, the lens's focal
length and the sensor's readout, each found from the image motion and stated with its uncertainty.

Each band of rows of each pair of frames moved (:func:`rsfix.path.bands.measure_bands`) by the camera's
turn between the instants its rows were read: row ``r`` of frame ``k`` at video time ``t_k + r tau``
(``docs/conventions.md``), so the band's increment runs from ``t_k + r tau`` to ``t_{k+1} + (r + dy) tau``,
in gyro time that minus the offset.  The gyro's rates, turned into the camera's axes by one of the 24
rotations among the signed axis permutations and less a constant bias, integrate over that interval to a
turn ``theta``; through the pinhole's small-rotation flow (``y`` the band's row from the centre; ``dx`` a weighted
mean of the band's points, ``mx`` and ``mx2`` their weighted mean column, about 0, and squared column from the
centre: :class:`rsfix.path.bands.BandColumns`) the band moves

    dx = -f theta_y (1 + mx2 / f^2) + y theta_z + mx y theta_x / f,   dy = f theta_x (1 + y^2 / f^2),
    roll = theta_z + y theta_y / f     (the band's halves, BandMotion.roll)

(``dy`` is the points' median with the roll's tilt taken out: the flow at the centre column.)  The points' mean
is exact where a median across the band held a share of the growth off-centre that depended on which points
matched: with a fixed spread in its place the focal length came out low at wide lenses (-4.4 % at 88 degrees).

For each axis mapping, offset and readout on a grid, focal length and bias are a linear least-squares fit
(``f`` and ``f * bias``); the best is refined on finer grids and the uncertainties come from the curvature
of the residual (offset, readout) and the fit's covariance (focal length).

``GyroSync.offset_s`` is video time minus gyro time for the same instant; ``synced`` is False, with the reason,
where the footage shows too little motion, the gyro does not explain it, or the offset or the axes are
ambiguous.  The readout may stay unobservable (steady turns look alike at every readout) while the sync holds:
the offset's uncertainty is then its profile with the readout anywhere in :data:`VALLEY_FRACTIONS` (the two trade
off along a valley), or with the readout fixed where it is given, and ``GyroSync.readout_note`` says which.
``GyroSync.check`` holds each band's measured and predicted motion (:func:`band_check`), the picture a sync is
checked by; :func:`frame_turns` gives the gyro's turn per frame after the sync.

Where the camera stabilised its own frames and recorded how (GoPro's CORI/IORI: :mod:`rsfix.gyro.in_camera`), the
frames are views of its virtual camera: the band's turn is then the gyro's composed with each frame's recorded warp
(``S_j^T theta + s_jk``), the same fit otherwise, and the readout found is the rolling shutter left in the
stabilised frames (about 0 where the camera removed it: :attr:`GyroSync.rolling_shutter_removed`).  The readout is
searched down to 0 (:data:`FINE_FRACTIONS`), its uncertainty there one-sided.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..path.bands import measure_bands
from .in_camera import InCameraOrientation, compose_turns
from .read import GyroLog

__all__ = ["GyroSync", "BandCheck", "AXIS_MAPPINGS", "synchronise", "sync_window", "band_observations", "band_check",
           "frame_turns", "parse_axes", "SEARCH_S", "VALLEY_FRACTIONS", "NO_ROLLING_SHUTTER"]

#: The offset is searched this far (s) on either side of the stated alignment (frame 0 at the log's time 0).
SEARCH_S = 0.2
#: The fit's minimum share of the image motion explained (R^2) for a sync.
MIN_MATCH = 0.8
#: A sync needs the offset within this (s, one standard deviation).
MAX_OFFSET_SIGMA_S = 0.003
#: The measured motion must be at least this (px rms per band) to synchronise on.
MIN_MOTION_PX = 0.3
#: Readout fractions searched.
FRACTIONS = np.round(np.arange(0.05, 1.0001, 0.05), 3)
#: Where the readout is not observable, the offset's uncertainty is its profile over these readout fractions.
VALLEY_FRACTIONS = (0.05, 1.0)
#: The readout is reported (and counts as observable) within this uncertainty (a share of the frame period).
MAX_READOUT_SIGMA = 0.05
#: The fine grid's readout fractions lie within these: down to 0, the least a readout can be (rows read the other
#: way are a scan direction, given apart), so that a readout of about 0 (the rolling shutter already removed, as
#: GoPro's HyperSmooth does) is found with its one-sided uncertainty (:func:`_parabola_sigma`).
FINE_FRACTIONS = (0.0, 1.2)
#: A readout found below this share of the frame period at two standard deviations is no rolling shutter left in the
#: frames: it would skew a frame by under a tenth of its motion from one frame to the next.
NO_ROLLING_SHUTTER = 0.1


def _proper_signed_permutations() -> np.ndarray:
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for i, (j, s) in enumerate(zip(perm, signs)):
                m[i, j] = s
            if np.linalg.det(m) > 0:
                out.append(m)
    return np.array(out)


#: The 24 rotations among the signed axis permutations: camera = M @ imu.
AXIS_MAPPINGS = _proper_signed_permutations()


def _axes_name(m: np.ndarray) -> str:
    """``"x=-y, y=x, z=z"``: each camera axis as the IMU's."""
    names = "xyz"
    parts = []
    for i in range(3):
        j = int(np.argmax(np.abs(m[i])))
        parts.append(f"{names[i]}={'-' if m[i, j] < 0 else ''}{names[j]}")
    return ", ".join(parts)


def parse_axes(text: str) -> np.ndarray:
    """``"x=-y, y=x, z=z"`` (each camera axis as the IMU's, as :func:`_axes_name` writes it) -> the rotation
    ``axes`` (camera = axes @ imu), one of :data:`AXIS_MAPPINGS`."""
    m = np.zeros((3, 3))
    parts = [p.strip().replace(" ", "") for p in text.split(",")]
    try:
        if len(parts) != 3:
            raise ValueError
        for part in parts:
            cam, imu = part.split("=")
            sign = -1.0 if imu.startswith("-") else 1.0
            m["xyz".index(cam), "xyz".index(imu.lstrip("+-"))] = sign
    except ValueError:
        m = np.zeros((3, 3))
    if not any(np.array_equal(m, a) for a in AXIS_MAPPINGS):
        raise InputError(f"IMU axes {text!r}: give each camera axis as one of the IMU's, a rotation (for example "
                         "\"x=-y, y=x, z=z\"): an odd number of minus signs where two axes swap places, an even number "
                         "otherwise (the others are mirrors)",
                         param="imu_axes")
    return m


#: The largest bias (rad/s, each axis) taken for a gyro's: a MEMS gyro's zero-rate offset is a few degrees per
#: second at most (0.1 rad/s is 5.7 deg/s).
BIAS_LIMIT_RAD_S = 0.1

@dataclass(frozen=True)
class GyroSync:
    """What synchronising a gyro with the footage found (module docstring).

    ``axes``: camera = axes @ imu; ``bias_rad_s`` in the IMU's axes; ``match``: the share of the bands'
    motion the gyro explains (R^2); ``residual_px``: the rms of what it leaves.
    """

    synced: bool
    reason: str
    offset_s: float | None = None
    offset_sigma_s: float | None = None
    axes: np.ndarray | None = None
    bias_rad_s: np.ndarray | None = None
    focal_px: float | None = None
    focal_sigma_px: float | None = None
    readout_fraction: float | None = None
    readout_sigma: float | None = None
    match: float | None = None
    residual_px: float | None = None
    pairs: int = 0
    readout_note: str = ""
    check: BandCheck | None = field(default=None, compare=False, repr=False)
    in_camera: str = ""  #: the recorded in-camera stabilisation the gyro was composed with ("" where none)

    @property
    def rolling_shutter_removed(self) -> bool:
        """The frames hold no rolling shutter: synced, and the readout found is below :data:`NO_ROLLING_SHUTTER`
        of the frame period at two standard deviations (the camera's own stabilisation removed it, as GoPro's
        HyperSmooth does)."""
        return bool(self.synced and self.readout_fraction is not None and self.readout_sigma is not None
                    and self.readout_fraction + 2 * self.readout_sigma < NO_ROLLING_SHUTTER)

    @property
    def bias_plausible(self) -> bool:
        """The bias found is one a gyro could have (at most :data:`BIAS_LIMIT_RAD_S` on each axis).  A larger one is
        image motion the turn does not explain (the camera moving past a near scene, the scene itself moving) that
        the fit took for a bias: the rows are then turned along the raw rates (:attr:`bias_used`)."""
        return self.bias_rad_s is not None and bool(np.all(np.abs(self.bias_rad_s) <= BIAS_LIMIT_RAD_S))

    @property
    def bias_used(self) -> np.ndarray:
        """The bias taken off the rates: the one found where it is plausible, else none."""
        return np.asarray(self.bias_rad_s, np.float64) if self.bias_plausible else np.zeros(3)

    def to_json(self) -> dict:
        """The ``gyro`` block's synchronisation fields of ``--json`` (``offset_ms``: video minus gyro time)."""
        ms = (lambda v: None if v is None else round(v * 1e3, 3))
        return {"synced": self.synced, "reason": self.reason, "offset_ms": ms(self.offset_s),
                "offset_uncertainty_ms": ms(self.offset_sigma_s),
                "axes": None if self.axes is None else _axes_name(self.axes),
                "bias_rad_s": None if self.bias_rad_s is None else [round(float(b), 5) for b in self.bias_rad_s],
                "bias_plausible": self.bias_plausible if self.synced else None,
                "focal_px": self.focal_px, "focal_uncertainty_px": self.focal_sigma_px,
                "readout_fraction": self.readout_fraction, "readout_uncertainty": self.readout_sigma,
                "match": self.match, "residual_px": self.residual_px, "pairs": self.pairs,
                "readout_note": self.readout_note, "in_camera_orientation": self.in_camera or None,
                "rolling_shutter_removed": self.rolling_shutter_removed if self.synced else None}


@dataclass(frozen=True)
class BandCheck:
    """The picture a sync is checked by: each band's measured displacement beside the one the synchronised gyro
    predicts (px, scan-oriented frame: from one frame to the next).

    ``t_s``: when the band's rows were read in the first frame of its pair (video clock); ``row``: its row.
    """

    t_s: np.ndarray
    row: np.ndarray
    measured_px: np.ndarray
    predicted_px: np.ndarray

    @property
    def residual_px(self) -> float:
        """The rms of what the gyro leaves (px)."""
        return float(np.sqrt(np.mean((self.measured_px - self.predicted_px) ** 2)))


@dataclass(frozen=True)
class _Bands:
    """The bands of every usable pair: row from the centre ``y``, displacement, roll, the mean column ``mx`` and
    squared column ``mx2`` of the points ``dx`` averages (from the centre), and the pair's times."""

    row: np.ndarray
    y: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    roll: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    mx: np.ndarray
    mx2: np.ndarray
    width: int
    height: int
    pairs: int


def band_observations(frames, times_s) -> _Bands:
    """Each pair's band displacements (``frames``: scan-oriented luma, ``times_s``: when each frame's first row
    is read, video clock)."""
    rows, dx, dy, roll, t0, t1, mx, mx2 = [], [], [], [], [], [], [], []
    prev, pairs = None, 0
    shape = None
    for f, t in zip(frames, times_s):
        shape = f.shape[:2]
        if prev is not None:
            bm = measure_bands(prev[0], f, columns=True)
            if bm is not None and bm.valid.sum() >= 3:
                ok = bm.valid & np.isfinite(bm.roll) & np.isfinite(bm.columns.dx_px)
                rows.append(bm.rows[ok])
                dx.append(bm.columns.dx_px[ok])
                mx.append(bm.columns.x_px[ok])
                mx2.append(bm.columns.x2_px2[ok])
                dy.append(bm.displacements[ok, 1])
                roll.append(bm.roll[ok])
                t0.append(np.full(ok.sum(), prev[1]))
                t1.append(np.full(ok.sum(), float(t)))
                pairs += 1
        prev = (f, float(t))
    h, w = shape if shape is not None else (0, 0)
    cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0))
    row = cat(rows)
    return _Bands(row, row - (h - 1) / 2, cat(dx), cat(dy), cat(roll), cat(t0), cat(t1), cat(mx), cat(mx2), w, h,
                  pairs)


@dataclass(frozen=True)
class _Rates:
    """The gyro as the fit sees it: the log, its rates' running integral (:func:`_cumulative`), and where the camera
    recorded its in-camera stabilisation, the recorded warp of each band's pair of frames
    (:meth:`~rsfix.gyro.in_camera.InCameraOrientation.image_change`: on the video clock, the frames' own, so
    computed once, not moved by the offset or the row time), which the picture's turn is the gyro's composed with
    (None: the frames are the camera's own views)."""

    log: GyroLog
    cum: np.ndarray
    image: tuple[np.ndarray, np.ndarray] | None = None


def _cumulative(log: GyroLog) -> np.ndarray:
    """The rates' trapezoid integral from the log's first sample, (N, 3) rad."""
    steps = (log.rate_rad_s[1:] + log.rate_rad_s[:-1]) / 2 * np.diff(log.t_s)[:, None]
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


@dataclass(frozen=True)
class _Fit:
    """One least-squares fit: its rss, parameters (f, f*bias_x, f*bias_y, bias_z), normal matrix (None where f was
    given), rows and the residuals of the displacements."""

    rss: float
    params: np.ndarray
    normal: np.ndarray | None
    rows: int
    residual: np.ndarray

    def focal_sigma(self) -> float | None:
        """The focal length's standard deviation from the fit's covariance (None where it was given)."""
        if self.normal is None:
            return None
        cov = self.rss / max(1, self.rows - 4) * np.linalg.pinv(self.normal)
        return float(np.sqrt(max(cov[0, 0], 0.0)))


def _turns(b: _Bands, g: _Rates, shift_s: float, row_time_s: float, maps: np.ndarray):
    """The picture's turn over each band's interval for each axis mapping of ``maps`` (K, 3, 3): (K, n, 3) rad,
    camera axes (the IMU's turn turned by the mapping; with a recorded in-camera stabilisation, the virtual camera's
    turn: :meth:`~rsfix.gyro.in_camera.InCameraOrientation.image_turns`), and the interval's length (s)."""
    a = b.t0 + b.row * row_time_s
    e = b.t1 + (b.row + b.dy) * row_time_s
    d = np.stack([np.interp(e - shift_s, g.log.t_s, g.cum[:, i]) - np.interp(a - shift_s, g.log.t_s, g.cum[:, i])
                  for i in range(3)], -1)
    theta = np.einsum("nj,kij->kni", d, maps)
    if g.image is not None:  # each frame's recorded warp
        theta = compose_turns(theta, *g.image)
    return theta, e - a


def _system(b: _Bands, theta: np.ndarray, dt: np.ndarray, f_prev: float | None):
    """The least-squares system ``A p = L`` for turns ``theta`` (K, n, 3) in camera axes (K mappings at once):
    ``A`` (K, m, 4), ``L`` (K, m); unknowns f, f*bias_x, f*bias_y, bias_z (camera axes).

    ``f_prev``: the wide-angle terms linearised about that focal length (None: left out, the narrow-angle
    model).  They make a band's motion ``theta (f + m / f)`` (``m`` its ``mx2`` or ``y^2``), and the roll's
    ``y theta_y / f``: Newton's step, ``f + m / f ~ f (1 - m / f_prev^2) + 2 m / f_prev``, converges in two or
    three (a step that held ``m / f_prev^2`` fixed took ``1 + m / f^2`` of ``f`` as known and converged by a
    factor of about 0.5 a step at 88 degrees: three left the focal length 1-2 % high).  The bias's own wide-angle
    terms are left out: a gyro's bias (at most a few degrees a second) grows off-centre by a small fraction of a
    pixel a frame, while a translation the gyro does not see (the camera moving past a near scene) moves every band
    alike, and the constant terms then take it without a growth it does not have (with it, 400 px/s of such motion
    put the focal length 4.6 % off and the readout 0.06)."""
    inv = 1.0 / f_prev if f_prev else 0.0
    rx, ry = b.mx2 * inv ** 2, b.y ** 2 * inv ** 2
    s = b.width / 4.0  # the roll's weight: radians as pixels at a quarter width
    has = np.isfinite(b.roll)
    zero = np.zeros_like(dt)
    tx, ty, tz = theta[..., 0], theta[..., 1], theta[..., 2]
    ax = np.stack(np.broadcast_arrays(-ty * (1 - rx), zero, dt, -b.y * dt), -1)
    ay = np.stack(np.broadcast_arrays(tx * (1 - ry), -dt, zero, zero), -1)
    ar = np.stack(np.broadcast_arrays(-b.y * ty * inv ** 2, zero, zero, -dt), -1)[:, has] * s
    lx = b.dx - b.y * tz - b.mx * b.y * inv * tx + 2 * ty * b.mx2 * inv
    ly = b.dy - 2 * tx * b.y ** 2 * inv
    lr = (b.roll - tz - 2 * b.y * ty * inv)[:, has] * s
    return np.concatenate([ax, ay, ar], 1), np.concatenate([lx, ly, lr], 1)


def _solve(b: _Bands, theta: np.ndarray, dt: np.ndarray, f_prev: float | None, focal_px) -> list[_Fit]:
    """Focal length and bias by linear least squares (normal equations, every mapping of ``theta`` (K, n, 3) at
    once); a fit whose focal length is not positive has an infinite rss (a mapping with two axes flipped fits as
    well with -f: only the lens's sign is physical)."""
    A, L = _system(b, theta, dt, f_prev)
    if focal_px is not None:  # f known: it moves to the left-hand side
        L = L - A[..., 0] * focal_px
        A = A[..., 1:]
    at = A.transpose(0, 2, 1)
    ata = at @ A
    p = np.linalg.solve(ata + 1e-12 * np.eye(ata.shape[-1]), at @ L[..., None])[..., 0]
    res = L - (A @ p[..., None])[..., 0]
    rss = (res * res).sum(axis=1)
    fits = []
    for j in range(len(p)):
        pj, normal = p[j], ata[j]
        if focal_px is not None:
            pj, normal = np.concatenate([[focal_px], pj]), None
        r = float(rss[j]) if pj[0] > 0 else float("inf")
        fits.append(_Fit(r, pj, normal, L.shape[1], res[j, :2 * len(b.dx)]))
    return fits


def _fit(b: _Bands, g: _Rates, m: np.ndarray, shift_s: float, row_time_s: float, focal_px,
         refine: bool = False) -> _Fit:
    theta, dt = _turns(b, g, shift_s, row_time_s, m[None])
    fit = _solve(b, theta, dt, None, focal_px)[0]
    for _ in range(3 if refine else 0):  # the wide-angle terms with the focal length found
        if not np.isfinite(fit.rss):
            break
        fit = _solve(b, theta, dt, float(fit.params[0]), focal_px)[0]
    return fit


def _coarse(b: _Bands, g: _Rates, period_s: float, fracs: np.ndarray, focal_px):
    """The best (rss, mapping index, shift, fraction) on the coarse grid (shifts within :data:`SEARCH_S` of the
    stated alignment, readout fractions ``fracs``), and each mapping's best rss."""
    best, per_map = (np.inf, 0, 0.0, 0.5), np.full(len(AXIS_MAPPINGS), np.inf)
    for shift in np.arange(-SEARCH_S, SEARCH_S + 1e-9, 0.005):
        for frac in fracs:
            tau = frac * period_s / b.height
            theta, dt = _turns(b, g, shift, tau, AXIS_MAPPINGS)
            rss = np.array([f.rss for f in _solve(b, theta, dt, None, focal_px)])
            per_map = np.minimum(per_map, rss)
            i = int(np.argmin(rss))
            if rss[i] < best[0]:
                best = (float(rss[i]), i, float(shift), float(frac))
    return best, per_map


def _parabola_sigma(xs: np.ndarray, rss: np.ndarray, noise_var: float, bound: float | None = None) -> tuple[float, float]:
    """The best ``x`` and its one-sigma half-width: the interval where ``rss(xs)`` stays within ``noise_var`` of
    its least (the profile's Delta chi^2 = 1, which holds for a flat-bottomed valley too: an offset and a readout
    that trade off), its middle as the estimate; inf where the interval reaches the grid's end, unless that end is
    ``bound``, the least ``x`` can physically be (a readout of 0): the interval then starts there."""
    k = int(np.argmin(rss))
    level = rss[k] + noise_var
    if not np.isfinite(rss[k]):
        return float(xs[k]), float("inf")

    def crossing(step: int) -> float | None:
        j = k
        while 0 <= j + step < len(xs) and rss[j + step] <= level:
            j += step
        if not 0 <= j + step < len(xs):
            return None
        a, b = rss[j], rss[j + step]
        frac = (level - a) / (b - a) if np.isfinite(b) and b != a else 0.0
        return float(xs[j] + frac * (xs[j + step] - xs[j]))

    lo, hi = crossing(-1), crossing(1)
    if lo is None and bound is not None and xs[0] == bound:
        lo = float(bound)
    if lo is None or hi is None:
        return float(xs[k]), float("inf")
    return (lo + hi) / 2, (hi - lo) / 2


def _floor(xs: np.ndarray, rss: np.ndarray) -> float:
    """The least of ``rss(xs)`` between grid points: the minimum of the parabola through the lowest three (the
    profile of one unknown with the other re-fitted, smooth where the grid is coarser than the valley).  Where
    the least lies on the grid's edge it is that value: the valley goes on beyond the grid, and a parabola
    through the edge's three points would reach below what the grid holds."""
    k = int(np.argmin(rss))
    if len(xs) < 3 or k in (0, len(xs) - 1):
        return float(rss[k])
    x, y = xs[k - 1:k + 2], rss[k - 1:k + 2]
    if not np.isfinite(y).all():
        return float(np.min(rss))
    c = np.polyfit(x - x[1], y, 2)
    return float(c[2] - c[1] ** 2 / (4 * c[0])) if c[0] > 0 else float(rss.min())


def _fine_fracs(frac0: float, given: float | None) -> np.ndarray:
    """The readout fractions of the fine grid: 0.01 steps within 0.1 of ``frac0`` (within :data:`FINE_FRACTIONS`),
    or the one given."""
    if given is not None:
        return np.array([given])
    return np.unique(np.clip(np.round(frac0 + np.arange(-0.1, 0.1 + 1e-9, 0.01), 4), *FINE_FRACTIONS))


def _refine(b: _Bands, g: _Rates, m, start: tuple[float, float], period_s: float, focal_px, given=None):
    """Offset and readout refined together (they trade off: a later offset looks like a longer readout for the
    middle band) on a fine grid about the coarse best ``start`` (shift, fraction), moved while the best lies on
    or next to its edge, with the wide-angle model; each one's sigma from its profile (the other re-fitted).  ``given``: the
    readout fraction, fixed (its sigma 0)."""
    shift0, frac0 = start
    for _ in range(4):
        shifts = shift0 + np.arange(-0.008, 0.008 + 1e-9, 0.0005)
        fracs = _fine_fracs(frac0, given)
        rss = np.array([[_fit(b, g, m, s, f * period_s / b.height, focal_px, refine=True).rss for f in fracs]
                        for s in shifts])
        i, j = np.unravel_index(int(np.argmin(rss)), rss.shape)
        # near the edge (within a step: the profile's floor lies between grid points) the grid moves
        edge_s = i <= 1 or i >= len(shifts) - 2
        edge_f = (j <= 1 and fracs[0] > FINE_FRACTIONS[0]) or (j >= len(fracs) - 2 and fracs[-1] < FINE_FRACTIONS[1])
        if not (edge_s or (edge_f and given is None)):
            break
        shift0, frac0 = float(shifts[i]), float(fracs[j])
    best = _fit(b, g, m, shifts[i], fracs[j] * period_s / b.height, focal_px, refine=True)
    noise = best.rss / max(1, best.rows - 4)
    shift, shift_sigma = _parabola_sigma(shifts, np.array([_floor(fracs, r) for r in rss]), noise)
    if given is not None:
        return shift, shift_sigma, float(given), 0.0
    frac, frac_sigma = _parabola_sigma(fracs, np.array([_floor(shifts, r) for r in rss.T]), noise, FINE_FRACTIONS[0])
    return shift, shift_sigma, float(np.clip(frac, fracs[0], fracs[-1])), frac_sigma


def _valley(b: _Bands, g: _Rates, m, shift: float, period_s: float, focal_px) -> tuple[float, float]:
    """The offset and its one-sigma half-width where the readout is not observable: the offset's profile with the
    readout re-fitted anywhere in :data:`VALLEY_FRACTIONS` (the valley they trade along: a readout longer by a
    share ``r`` of the frame period moves the best offset by about ``r / 2`` of it), in 0.5 ms steps."""
    fit0 = _fit(b, g, m, shift, 0.5 * period_s / b.height, focal_px, refine=True)
    f_prev = float(fit0.params[0]) if np.isfinite(fit0.rss) else None
    lo, hi = VALLEY_FRACTIONS
    fracs = np.round(np.arange(lo, hi + 1e-9, 0.05), 3)
    shifts = shift + np.arange(-0.75 * period_s, 0.75 * period_s + 1e-9, 0.0005)

    def rss(s: float, f: float) -> float:
        theta, dt = _turns(b, g, s, f * period_s / b.height, m[None])
        return _solve(b, theta, dt, f_prev, focal_px)[0].rss

    grid = np.array([[rss(s, f) for f in fracs] for s in shifts])
    noise = float(grid.min()) / max(1, 2 * len(b.dx) + int(np.isfinite(b.roll).sum()) - 4)  # the fit's rows
    return _parabola_sigma(shifts, np.array([_floor(fracs, r) for r in grid]), noise)


def _select(b: _Bands, keep: np.ndarray) -> _Bands:
    """The bands ``keep`` says."""
    return _Bands(b.row[keep], b.y[keep], b.dx[keep], b.dy[keep], b.roll[keep], b.t0[keep], b.t1[keep], b.mx[keep],
                  b.mx2[keep], b.width, b.height, len(np.unique(b.t0[keep])))


def _covered(b: _Bands, log: GyroLog, period_s: float) -> _Bands:
    """The bands whose interval lies within the log at every offset searched (a log that starts after the clip's
    first frames, or ends before its last, leaves those out: the same bands at every offset)."""
    start = b.t0 - SEARCH_S - 0.01
    end = b.t1 + 1.2 * period_s + SEARCH_S + 0.01
    return _select(b, (start >= log.t_s[0]) & (end <= log.t_s[-1]))


def _readout(frac: float, frac_sigma: float, given: float | None) -> tuple[bool, str]:
    """Whether the readout was observable, and the note that says how the offset's uncertainty was found."""
    if given is not None:
        return False, f"the readout was given ({given:g} of the frame period): the offset's uncertainty is with it fixed"
    if frac_sigma <= MAX_READOUT_SIGMA:
        return True, ""
    lo, hi = VALLEY_FRACTIONS
    spread = f"+- {frac_sigma:.2f}" if np.isfinite(frac_sigma) else "and every other readout"
    return False, (f"the readout is not observable in this footage ({frac:.2f} {spread} of the frame "
                   f"period fit alike): the offset's uncertainty is its profile over readouts {lo:.2f}-{hi:.2f} of the "
                   "frame period (give the readout to fix it)")


def _reason(f: float, match: float, shift_sigma: float, ambiguous_axes: bool, note: str) -> str:
    """Why the fit is no sync ("" where it is one)."""
    if f <= 0:
        return "the gyro's turns do not move the picture the way a lens would (the focal length fits below 0)"
    if match < MIN_MATCH:
        return f"the gyro explains too little of the footage's motion (R^2 {match:.2f}, {MIN_MATCH} needed)"
    if not shift_sigma <= MAX_OFFSET_SIGMA_S:
        return f"the clock offset is ambiguous (+- {shift_sigma * 1e3:.1f} ms)" + (f"; {note}" if note else "")
    if ambiguous_axes:
        return "the footage's motion does not tell the IMU's axes apart (two mappings fit alike)"
    return ""


def _check(b: _Bands, fit: _Fit, shift_s: float, row_time_s: float) -> BandCheck:
    """The bands' measured displacements beside the fit's prediction (what it leaves is its residual)."""
    n = len(b.dx)
    measured = np.stack([b.dx, b.dy], -1)
    predicted = measured - np.stack([fit.residual[:n], fit.residual[n:2 * n]], -1)
    return BandCheck(b.t0 + b.row * row_time_s, b.row, measured, predicted)


def band_check(sync: GyroSync) -> BandCheck | None:
    """Each band's measured and gyro-predicted displacement of a synchronised ``sync`` (None where it is not)."""
    return sync.check if sync.synced else None


def frame_turns(log: GyroLog, sync: GyroSync, times_s) -> np.ndarray:
    """The gyro's turn (rad, camera axes, less its bias) from each frame's start (``times_s``, video clock) to the
    next's, after ``sync``: shape (N, 3), the last row NaN (no next frame)."""
    t = np.asarray(times_s, np.float64) - sync.offset_s
    cum = _cumulative(log)
    at = np.stack([np.interp(t, log.t_s, cum[:, i]) for i in range(3)], -1)
    turn = (np.diff(at, axis=0) - np.diff(t)[:, None] * sync.bias_rad_s) @ sync.axes.T
    outside = (t[1:] > log.t_s[-1]) | (t[:-1] < log.t_s[0])
    turn[outside] = np.nan
    return np.vstack([turn, np.full((1, 3), np.nan)])


def sync_window(log: GyroLog, times_s, count: int, in_camera: InCameraOrientation | None = None) -> int:
    """The first of the ``count`` consecutive frames (``times_s``: each frame's start, video clock, at the stated
    alignment) over which the picture turns the most by the gyro (composed with ``in_camera`` where given): the
    window a sync sees the most motion in (a clip that holds still for its first seconds and turns later, as the
    shared GoPro MAX clip does, is synchronised where it turns).  0 where there are ``count`` frames or fewer.
    The offset (within :data:`SEARCH_S`) moves the window's turn little: it is read at the stated alignment."""
    t = np.asarray(times_s, np.float64)
    if len(t) <= count:
        return 0
    cum = _cumulative(log)
    at = np.stack([np.interp(t, log.t_s, cum[:, i]) for i in range(3)], -1)
    theta = np.diff(at, axis=0)[None]
    if in_camera is not None:  # the image's turn (the log's axes taken for the camera's: only its size counts)
        theta = in_camera.image_turns(theta, t, t[:-1], t[1:])
    energy = np.concatenate([[0.0], np.cumsum(np.sum(theta[0] ** 2, -1))])
    pairs = count - 1
    return int(np.argmax(energy[pairs:] - energy[:-pairs]))


def _motion_refusal(b: _Bands, log: GyroLog, times: np.ndarray) -> str:
    """Why the footage cannot be synchronised on before any fit ("" where it can)."""
    if b.pairs < 8:
        return f"too few frame pairs with measurable motion ({b.pairs}; 8 needed)"
    motion = float(np.sqrt(np.mean(b.dx ** 2 + b.dy ** 2)))
    if motion < MIN_MOTION_PX:
        return f"the footage shows too little motion to synchronise on ({motion:.2f} px a band)"
    if log.t_s[0] > times[0] + SEARCH_S or log.t_s[-1] < times[-1] - SEARCH_S:
        return (f"the gyro log ({log.t_s[0]:.2f}-{log.t_s[-1]:.2f} s) does not cover the clip "
                f"({times[0]:.2f}-{times[-1]:.2f} s): if the two clocks differ, give each frame's time on the log's "
                "clock with --frame-times FILE")
    return ""


def synchronise(frames, times_s, log: GyroLog, *, focal_px: float | None = None,
                readout_fraction: float | None = None, in_camera: InCameraOrientation | None = None) -> GyroSync:
    """Synchronise ``log`` with ``frames`` (scan-oriented luma, in order; ``times_s``: each frame's start, video
    clock, with the stated alignment: video time 0 at the log's time 0, or the frames' times on the log's clock).
    ``readout_fraction``: the readout, where it is known (then fixed).  ``in_camera``: the orientations the camera's
    own stabilisation recorded, one per frame from the first of ``frames`` (GoPro CORI/IORI,
    :mod:`rsfix.gyro.in_camera`): the footage's motion is then compared with the gyro's turn composed with them, the
    virtual camera's, and the readout found is the rolling shutter left in the stabilised frames.  See the module
    docstring."""
    times = np.asarray(list(times_s), np.float64)
    b = band_observations(frames, times)
    period = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    why = _motion_refusal(b, log, times)
    if not why:
        b = _covered(b, log, period)
        why = "" if b.pairs >= 8 else f"the gyro log covers too few of the frame pairs ({b.pairs}; 8 needed)"
    through = "" if in_camera is None else in_camera.source
    if why:
        return GyroSync(False, why, pairs=b.pairs, in_camera=through)
    g = _Rates(log, _cumulative(log), None if in_camera is None else in_camera.image_change(times, b.t0, b.t1))
    fracs = FRACTIONS if readout_fraction is None else np.array([float(readout_fraction)])
    (rss, i, shift0, frac0), per_map = _coarse(b, g, period, fracs, focal_px)
    if not np.isfinite(rss):
        return GyroSync(False, "the gyro's turns explain none of the footage's motion: no axis mapping and offset "
                               "fits with a positive focal length", pairs=b.pairs, in_camera=through)
    m = AXIS_MAPPINGS[i]
    shift, shift_sigma, frac, frac_sigma = _refine(b, g, m, (shift0, frac0), period, focal_px, readout_fraction)
    observable, note = _readout(frac, frac_sigma, readout_fraction)
    if readout_fraction is None and not observable:
        shift, shift_sigma = _valley(b, g, m, shift, period, focal_px)
    others = np.sort(per_map)[1] if len(per_map) > 1 else np.inf
    return _result(b, g, m, (shift, shift_sigma), (frac, frac_sigma, observable, note), (period, focal_px, through),
                   others < 1.2 * rss)


def _result(b: _Bands, g: _Rates, m: np.ndarray, offset: tuple, readout: tuple, given: tuple,
            ambiguous_axes: bool) -> GyroSync:
    """The :class:`GyroSync` of the fit at the offset ``(shift, sigma)`` and readout ``(fraction, sigma,
    observable, note)`` found (``given``: the frame period, the focal length where given, and the recorded
    stabilisation's name, "" where none): synced, or why not with how well it matched."""
    (shift, shift_sigma), (frac, frac_sigma, observable, note), (period_s, focal_px, through) = offset, readout, given
    tau = frac * period_s / b.height
    fit = _fit(b, g, m, shift, tau, focal_px, refine=True)
    obs = np.concatenate([b.dx, b.dy])
    match = float(1.0 - (fit.residual @ fit.residual) / max(float(((obs - obs.mean()) ** 2).sum()), 1e-12))
    f = float(fit.params[0])
    bias_cam = np.array([fit.params[1] / f, fit.params[2] / f, fit.params[3]]) if f > 0 else np.full(3, np.nan)
    reason = _reason(f, match, shift_sigma, ambiguous_axes, note)
    residual = float(np.sqrt(np.mean(fit.residual ** 2)))
    if f <= 0:  # no lens moves the picture that way: no match to speak of
        return GyroSync(False, reason, pairs=b.pairs, in_camera=through)
    if reason:  # what was fitted is no sync: only how well it matched is said
        return GyroSync(False, reason, match=match, residual_px=residual, pairs=b.pairs, readout_note=note,
                        in_camera=through)
    if observable and frac > 1.0:  # no sensor reads a frame for longer than its period
        note = (note + "; " if note else "") + f"the fit's readout {frac:.3f} of the frame period is taken as 1"
        frac = 1.0
    return GyroSync(True, "", shift, shift_sigma, m, m.T @ bias_cam, f if focal_px is None else focal_px,
                    fit.focal_sigma(), frac if observable else None, frac_sigma if observable else None, match,
                    residual, b.pairs, note, _check(b, fit, shift, tau), in_camera=through)
