"""The L1-optimal camera path (Grundmann, Kwatra and Essa 2011), by a primal-dual interior-point method.

Per axis and shot, the smoothed path ``S`` (K,) of the measured path ``P`` minimises
``w1 |D1 S|_1 + w2 |D2 S|_1 + w3 |D3 S|_1`` (first, second and third differences, per frame) subject to
``|S_k - P_k| <= m_k``, the crop's margin: a linear programme whose optimum holds the view still where the
margin allows, pans at a constant speed elsewhere and eases between (the paper's weights 10, 1, 100).

Notes
-----
OpenCV's ``cv2.solveLP`` (a dense-tableau simplex) reported this bounded problem unbounded at 20 frames, lost
it at 40 and took 3 s at 60 (``docs/log/design-notes.md`` 6.7), so the programme is solved here in its inequality
form, ``min c'y`` with ``G y <= h``, ``y = (S, e)`` and ``e >= |D S|``, by Mehrotra's predictor-corrector.
Eliminating ``e`` leaves one system per step in ``S`` alone, ``(D' diag(4 w1 w2 / (w1 + w2)) D + w3 + w4) dS
= r`` with the constraints' scalings ``w``, banded with half-width 3: each step costs O(K).  Every iterate
is strictly inside the box, so the constraint holds exactly.

References
----------
M. Grundmann, V. Kwatra, I. Essa, "Auto-directed video stabilization with robust L1 optimal camera paths",
CVPR 2011.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["L1_WEIGHTS", "L1Result", "l1_path"]

#: The paper's weights of the first, second and third differences.
L1_WEIGHTS = (10.0, 1.0, 100.0)
#: The difference operators' coefficients (``D_j S`` at k is ``sum_a c[a] S[k + a]``).
_DIFFS = ((-1.0, 1.0), (1.0, -2.0, 1.0), (-1.0, 3.0, -3.0, 1.0))


@dataclass(frozen=True)
class L1Result:
    """The smoothed path ``path`` (K,), the programme's objective, the interior-point steps taken and whether
    the duality gap closed to the tolerance (else the best strictly feasible iterate)."""

    path: np.ndarray
    objective: float
    iterations: int
    converged: bool


class _Problem:
    """The differences stacked (orders j with K > j), their weights per row, and ``G``'s products."""

    def __init__(self, n: int, weights) -> None:
        self.n = n
        self.orders = [(c, w) for c, w in zip(_DIFFS, weights) if n > len(c) - 1 and w > 0]
        self.sizes = [n - len(c) + 1 for c, _ in self.orders]
        self.cw = np.concatenate([np.full(s, w) for s, (_, w) in zip(self.sizes, self.orders)] or [np.zeros(0)])

    def d(self, s: np.ndarray) -> np.ndarray:
        """``D S`` (all orders stacked)."""
        return np.concatenate([sum(ca * s[a:a + m] for a, ca in enumerate(c)) for (c, _), m in
                               zip(self.orders, self.sizes)] or [np.zeros(0)])

    def dt(self, v: np.ndarray) -> np.ndarray:
        """``D' v``."""
        out, at = np.zeros(self.n), 0
        for (c, _), m in zip(self.orders, self.sizes):
            for a, ca in enumerate(c):
                out[a:a + m] += ca * v[at:at + m]
            at += m
        return out

    def band(self, g: np.ndarray, diag: np.ndarray) -> np.ndarray:
        """``D' diag(g) D + diag(diag)`` as its lower band: ``b[d, i] = M[i, i - d]``, d = 0..3."""
        b = np.zeros((4, self.n))
        b[0] += diag
        at = 0
        for (c, _), m in zip(self.orders, self.sizes):
            gj = g[at:at + m]
            for a, ca in enumerate(c):
                for bb in range(a + 1):
                    b[a - bb, a:a + m] += gj * ca * c[bb]  # row k: M[k + a, k + bb]
            at += m
        return b


def _band_solve(b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solve the symmetric positive definite banded system (lower band ``b``, half-width 3) by Cholesky."""
    n = b.shape[1]
    m = [b[d].tolist() for d in range(4)]
    lo = [[0.0] * n for _ in range(4)]  # lo[d][i] = L[i, i - d]
    for i in range(n):
        for d in range(min(3, i), 0, -1):
            j = i - d
            s = m[d][i] - sum(lo[d + e][i] * lo[e][j] for e in range(1, 4 - d) if j - e >= 0)
            lo[d][i] = s / lo[0][j]
        s = m[0][i] - sum(lo[d][i] ** 2 for d in range(1, min(3, i) + 1))
        lo[0][i] = math.sqrt(max(s, 1e-300))
    y = r.tolist()
    for i in range(n):
        y[i] = (y[i] - sum(lo[d][i] * y[i - d] for d in range(1, min(3, i) + 1))) / lo[0][i]
    for i in range(n - 1, -1, -1):
        y[i] = (y[i] - sum(lo[d][i + d] * y[i + d] for d in range(1, min(3, n - 1 - i) + 1))) / lo[0][i]
    return np.array(y)


def _step_to_boundary(x: np.ndarray, dx: np.ndarray) -> float:
    neg = dx < 0
    return float(min(1.0, np.min(-x[neg] / dx[neg]))) if neg.any() else 1.0


@dataclass(frozen=True)
class _Iterate:
    """A strictly feasible point: the path ``s``, the bounds ``e >= |D S|``, and the slacks and multipliers of the
    four blocks of constraints, ``e - DS >= 0``, ``e + DS >= 0``, ``hi - S >= 0``, ``S - lo >= 0``."""

    s: np.ndarray
    e: np.ndarray
    sl: list
    lam: list

    @classmethod
    def start(cls, pr: _Problem, p: np.ndarray, room: np.ndarray) -> "_Iterate":
        """The measured path, ``e`` one above ``|D P|``: feasible both ways."""
        ds = pr.d(p)
        e = np.abs(ds) + 1.0
        return cls(p.copy(), e, [e - ds, e + ds, room.copy(), room.copy()],
                   [pr.cw / 2, pr.cw / 2, np.ones(pr.n), np.ones(pr.n)])

    def longest(self, d_sl: list, d_lam: list) -> float:
        """The longest step along ``(d_sl, d_lam)`` that keeps every slack and multiplier >= 0 (at most 1)."""
        return min(min(_step_to_boundary(a, b) for a, b in zip(self.sl, d_sl)),
                   min(_step_to_boundary(a, b) for a, b in zip(self.lam, d_lam)))

    def moved(self, alpha: float, d_s, d_e, d_sl: list, d_lam: list) -> "_Iterate":
        return _Iterate(self.s + alpha * d_s, self.e + alpha * d_e, [a + alpha * b for a, b in zip(self.sl, d_sl)],
                        [a + alpha * b for a, b in zip(self.lam, d_lam)])


@dataclass(frozen=True)
class _Residuals:
    """How far an iterate is from optimal: the dual residuals (``c + G' lam``, in ``S`` and in ``e``), the primal
    ones (``G y + s - h``, per block), ``D S`` and the duality gap."""

    rd_s: np.ndarray
    rd_e: np.ndarray
    rp: list
    ds: np.ndarray
    gap: float

    @classmethod
    def of(cls, pr: _Problem, x: _Iterate, p: np.ndarray, room: np.ndarray) -> "_Residuals":
        ds = pr.d(x.s)
        rp = [ds - x.e + x.sl[0], -ds - x.e + x.sl[1], x.s + x.sl[2] - (p + room), -x.s + x.sl[3] + (p - room)]
        return cls(pr.dt(x.lam[0] - x.lam[1]) + x.lam[2] - x.lam[3], pr.cw - x.lam[0] - x.lam[1], rp, ds,
                   float(sum(a @ b for a, b in zip(x.sl, x.lam))))


@dataclass(frozen=True)
class _Newton:
    """The Newton system at an iterate, ``e`` eliminated: the constraints' scalings ``w = lam / sl`` and the banded
    matrix in ``S`` alone."""

    pr: _Problem
    x: _Iterate
    res: _Residuals
    w: list
    mat: np.ndarray

    @classmethod
    def at(cls, pr: _Problem, x: _Iterate, res: _Residuals) -> "_Newton":
        w = [b / a for a, b in zip(x.sl, x.lam)]
        mat = pr.band(4 * w[0] * w[1] / (w[0] + w[1]), w[2] + w[3])
        # a path held still may move as a whole within the box: the system is singular along constants as the box's
        # multipliers vanish; a ridge far below the rest keeps the factorisation defined
        mat[0] += 1e-13 * max(float(mat[0].max()), 1.0)
        return cls(pr, x, res, w, mat)

    def direction(self, rc: list) -> tuple:
        """``(d_s, d_e, d_sl, d_lam)`` for the complementarity right-hand side ``rc`` (per block)."""
        pr, w, sl, lam, rp = self.pr, self.w, self.x.sl, self.x.lam, self.res.rp
        q = [wi * rpi + rci / si for wi, rpi, rci, si in zip(w, rp, rc, sl)]
        g_s = -self.res.rd_s - (pr.dt(q[0] - q[1]) + q[2] - q[3])
        g_e = -self.res.rd_e + q[0] + q[1]
        we = w[0] + w[1]
        d_s = _band_solve(self.mat, g_s - pr.dt((w[1] - w[0]) / we * g_e))
        dd = pr.d(d_s)
        d_e = (g_e - (w[1] - w[0]) * dd) / we
        gd = [dd - d_e, -dd - d_e, d_s, -d_s]
        d_lam = [wi * (gi + rpi) + rci / si for wi, gi, rpi, rci, si in zip(w, gd, rp, rc, sl)]
        d_sl = [(rci - si * dl) / li for rci, si, dl, li in zip(rc, sl, d_lam, lam)]
        return d_s, d_e, d_sl, d_lam


def _predictor_corrector(pr: _Problem, x: _Iterate, res: _Residuals) -> _Iterate | None:
    """Mehrotra's step from ``x``: the affine direction, the centring it asks for, the corrected direction; None
    where rounding lost it."""
    cnt = 2 * (len(pr.cw) + pr.n)
    mu = res.gap / cnt
    newton = _Newton.at(pr, x, res)
    aff = newton.direction([-a * b for a, b in zip(x.sl, x.lam)])
    alpha = x.longest(aff[2], aff[3])
    mu_aff = sum((a + alpha * da) @ (b + alpha * db) for a, da, b, db in zip(x.sl, aff[2], x.lam, aff[3])) / cnt
    sigma = (mu_aff / mu) ** 3
    d_s, d_e, d_sl, d_lam = newton.direction([-a * b - da * db + sigma * mu
                                              for a, b, da, db in zip(x.sl, x.lam, aff[2], aff[3])])
    alpha = min(1.0, 0.99 * x.longest(d_sl, d_lam))
    if not (np.isfinite(alpha) and np.isfinite(d_s).all()):
        return None
    return x.moved(alpha, d_s, d_e, d_sl, d_lam)


def l1_path(positions, margins, *, weights=L1_WEIGHTS, tol: float = 1e-8, max_iter: int = 80) -> L1Result:
    """The L1-optimal smoothing of one axis of a path within a margin.

    Parameters
    ----------
    positions : ndarray of shape (K,)
        The measured path ``P`` (px, or rad for the roll).
    margins : float or ndarray of shape (K,)
        How far ``S_k`` may lie from ``P_k`` (>= 0; the crop's room).
    weights : three floats
        Of ``|D1 S|``, ``|D2 S|`` and ``|D3 S|`` (the paper's 10, 1, 100).
    tol : float
        The duality gap at which it stops, relative to the objective (at least ``tol`` per frame).

    Returns
    -------
    L1Result
        ``path`` satisfies ``|path - P| <= margins`` exactly.

    Examples
    --------
    >>> p = np.array([0.0, 1.0, -1.0, 1.0, -1.0, 0.0])
    >>> bool(np.abs(l1_path(p, 1.0).path).max() < 1e-6)  # shake within the margin: held still
    True
    """
    p = np.asarray(positions, np.float64)
    room = np.broadcast_to(np.maximum(np.asarray(margins, np.float64), 0.0), p.shape).copy()
    pr = _Problem(len(p), weights)
    if len(p) < 2 or not pr.orders:
        return L1Result(p.copy(), 0.0, 0, True)
    lo_b, hi_b = p - room, p + room
    room = np.maximum(room, 1e-9)  # a zero margin: S = P (the interior then has width 2e-9)
    x = _Iterate.start(pr, p, room)
    it, converged = 0, False
    for it in range(1, max_iter + 1):
        res = _Residuals.of(pr, x, p, room)
        if res.gap <= tol * max(float(pr.cw @ np.abs(res.ds)), pr.n):
            converged = True
            break
        step = _predictor_corrector(pr, x, res)
        if step is None:
            break  # lost to rounding: the last iterate is strictly feasible
        x = step
    out = np.clip(x.s, lo_b, hi_b)
    return L1Result(out, float(pr.cw @ np.abs(pr.d(out))), it, converged)
