"""Rigid-scene trajectories for the dense model: a camera moving at constant 3D velocity.

The dense model (:mod:`rsfix.dense`) gives each pixel a constant *image* velocity.  That is
exact for rotation and for translation parallel to the image, but a camera that moves towards
the scene (a vehicle, a walker) sees every point accelerate away from the focus of expansion
(FOE): with translation ``V`` and depth ``Z`` of a point, ``x(t) - e = (x(0) - e) / (1 - t/T)``,
``T = Z / V_z`` the time to contact and ``e`` the FOE (exact for any point of a static scene
and any constant translation; rotation adds its own flow).  The flow between two frames is
the mean velocity over the pair; correcting a row needs the velocity between that row's
instant and the anchor's, later or earlier in the point's acceleration.  Conventions (axes,
units, time) are in ``docs/conventions.md``.

Model (``trajectory="rigid"``): the image velocity is a rotation flow plus a radial flow,
``v(p) = w(p) + lambda(p) (p - e)``, with ``w(p) = (w_x + w_r (y - c_y), w_y - w_r (x - c_x))``
(pan/tilt as a uniform flow, roll about the centre ``c``; with the lens's focal length, if known,
the pan and tilt flows grow off-centre as a pinhole's do, :func:`rotation_flow`) and
``lambda(p)`` free per pixel (depth).  :func:`fit_rigid_motion` finds ``e`` and ``w`` from the
constant-velocity field: for each candidate ``e`` the rotation is the robust least-squares fit
of the component of ``v`` normal to ``p - e`` (that component must be rotation), and the
candidate with the smallest robust residual wins (a grid over and around the frame, then
refined; directions at infinity, i.e. no motion along the optical axis, compete and mean
"constant velocity").  Textured pixels only: a flat wall's flow says nothing.

For a pixel p1 (time ``t1``) whose flow to a neighbour (time ``tn``) is ``f``: the rotation's
share ``w (tn - t1)`` moves linearly; the radial remainder's ratio ``k = 1 + f_r . s / |s|^2``,
``s = p1 - e``, fixes ``1/T = (k - 1) / (k tn - t1)``, and the point's displacement to the
anchor ``ta`` is ``s (ta - t1) / (T - ta)``; what is neither (flow normal to ``s`` beyond the
rotation) moves linearly.  Divided by ``ta - t1``, this is the *effective velocity* that the
dense model's maps use in place of the constant one (:func:`rigid_velocity`).  With no
motion along the axis (``1/T = 0``) it is the constant velocity exactly.

Safety: the effective velocity differs from the constant one by at most ``max_change`` (10 %)
of its length, so a wrong fit costs little.  Two frames show the flow's radial structure, not
the acceleration itself, and a scene at one depth cannot tell a moved FOE from a pan (both are
``lambda (p - e) + w`` with one ``lambda``): a small ridge prior on the rotation picks the
explanation with the least rotation.  Measured on the shared pairs: ``docs/log/design-notes.md``
(it helps vehicle footage and can cost a little elsewhere; the default `auto` takes it for a frame with one
neighbour since issue #36: fresh cases of a camera moving forward gain, pans and objects lose nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..image.sampling import pixel_grid
from ..rs.rotation import rotation_flow
from ..rs.scaler import exact_velocity

__all__ = ["RigidMotion", "rotation_flow", "fit_rigid_motion", "rigid_velocity"]


@dataclass(frozen=True)
class RigidMotion:
    """The rigid-scene motion of one frame (:func:`fit_rigid_motion`).

    Attributes
    ----------
    foe : (x, y) or None
        Focus of expansion in pixels; None when the best fit has no motion along the optical axis
        (then the trajectories are straight and the constant-velocity model is exact).
    rotation : (w_x, w_y, w_r)
        Rotation flow: uniform ``(w_x, w_y)`` in px/s and roll ``w_r`` in rad/s about the centre.
    residual_px : float
        Root-mean-square robust residual of the fit, in pixels per neighbour interval.
    samples : int
        Textured pixels used.
    """

    foe: tuple[float, float] | None
    rotation: tuple[float, float, float]
    residual_px: float
    samples: int
    focal_px: float | None = None


def _fit_rotations(p, u, centre, candidates, robust_px: float, focal_px: float | None, prior: float):
    """For each candidate FOE (x, y, 1) or direction (dx, dy, 0): rotation and robust cost.

    The rotation flow (:func:`rotation_flow`) is linear in its three parameters; its component
    along the normal n of the radial direction is fitted to the flow's.
    """
    c = np.asarray(candidates, np.float64)
    finite = c[:, 2:3] != 0
    dx = np.where(finite, p[None, :, 0] - c[:, 0:1], c[:, 0:1])             # (C, P) radial directions
    dy = np.where(finite, p[None, :, 1] - c[:, 1:2], c[:, 1:2])
    norm = np.maximum(np.hypot(dx, dy), 1e-9)
    nx, ny = -dy / norm, dx / norm                                           # normals
    xc, yc = p[:, 0] - centre[0], p[:, 1] - centre[1]
    basis = [rotation_flow(xc, yc, r, focal_px) for r in np.eye(3)]
    a = tuple(nx * bx + ny * by for bx, by in basis)                         # 3 x (C, P)
    b = nx * u[:, 0] + ny * u[:, 1]
    w = np.ones(b.shape)
    radius = np.hypot(*centre)
    scale = np.array([1.0, 1.0, radius])                                     # roll in px at the corners
    for _ in range(3):  # iteratively reweighted least squares (Huber-like)
        aw = [ai * w for ai in a]
        normal = np.stack([np.stack([(awi * aj).sum(axis=1) for aj in a], axis=-1) for awi in aw], axis=-2)
        rhs = np.stack([(awi * b).sum(axis=1) for awi in aw], axis=-1)
        ridge = (prior * w.sum(axis=1) + 1e-9)[:, None, None] * np.diag(scale ** 2)
        rot = np.linalg.solve(normal + ridge, rhs[..., None])[..., 0]         # (C, 3)
        r = np.abs(b - sum(ai * rot[:, i:i + 1] for i, ai in enumerate(a)))
        w = 1.0 / np.maximum(r, 1.0)
    cost = np.mean(np.minimum(r, robust_px) ** 2, axis=1) + prior * ((rot * scale) ** 2).sum(axis=1)
    return rot, cost


def fit_rigid_motion(velocity: np.ndarray, luma: np.ndarray, dt_s: float, *, samples: int = 1200,
                     robust_px: float = 3.0, rotation_prior: float = 1e-3,
                     focal_px: float | None = None) -> RigidMotion:
    """The FOE and rotation that best explain a constant-velocity field (module docstring).

    Parameters
    ----------
    velocity : ndarray of shape (H, W, 2)
        Constant-velocity field in px/s (NaN where unknown).
    luma : ndarray of shape (H, W), uint8
        The frame, for choosing textured pixels (minimum eigenvalue of the structure tensor above
        its median).
    dt_s : float
        The neighbour interval; residuals are measured in pixels over it.
    samples : int
        Size of the regular grid of pixels the fit looks at (half of them, the textured ones, are
        used).
    robust_px : float
        Residuals are capped at this when comparing candidates.
    rotation_prior : float
        Weight of a ridge penalty on the rotation (per px^2 of its flow over the interval, the roll
        at the frame's corner).  A scene at one depth cannot tell a moved FOE from a pan (both
        are ``lambda (p - e) + w``); the prior picks the explanation with the least rotation.
    focal_px : float, optional
        The lens's focal length in pixels (:func:`focal_from_fov`), for the rotation flow's growth
        off-centre; None is the narrow-angle limit (uniform pan and tilt).

    Returns
    -------
    RigidMotion
    """
    h, w = velocity.shape[:2]
    step = max(1, int(round(np.sqrt(h * w / samples))))
    texture = cv2.cornerMinEigenVal(np.ascontiguousarray(luma), 5)[::step, ::step].ravel()
    gx, gy = pixel_grid(h, w)
    p = np.dstack([gx, gy])[::step, ::step].reshape(-1, 2).astype(np.float64)
    u = velocity[::step, ::step].reshape(-1, 2).astype(np.float64) * abs(dt_s)  # px per interval
    keep = np.isfinite(u).all(axis=1) & (texture > np.median(texture))
    p, u = p[keep], u[keep]
    if len(p) < 50:
        return RigidMotion(None, (0.0, 0.0, 0.0), float("nan"), int(len(p)))
    centre = ((w - 1) / 2, (h - 1) / 2)
    angles = np.linspace(0, np.pi, 16, endpoint=False)
    cands = [(x, y, 1.0) for x in np.linspace(-3 * w, 4 * w, 12) for y in np.linspace(-3 * h, 4 * h, 12)]
    cands += [(np.cos(t), np.sin(t), 0.0) for t in angles]
    rot, cost = _fit_rotations(p, u, centre, cands, robust_px, focal_px, rotation_prior)
    i = int(np.argmin(cost))
    best, best_rot, best_cost = cands[i], rot[i], cost[i]
    if best[2]:
        for span in (w / 2, w / 6, w / 18, w / 54):  # refine around the best finite FOE
            offs = np.linspace(-span, span, 7)
            local = [(best[0] + dx, best[1] + dy, 1.0) for dx in offs for dy in offs]
            rot, cost = _fit_rotations(p, u, centre, local, robust_px, focal_px, rotation_prior)
            j = int(np.argmin(cost))
            if cost[j] < best_cost:
                best, best_rot, best_cost = local[j], rot[j], cost[j]
    rotation = tuple(float(x) / abs(dt_s) for x in best_rot)
    foe = (float(best[0]), float(best[1])) if best[2] else None
    return RigidMotion(foe, rotation, float(np.sqrt(best_cost)), int(len(p)), focal_px)


def rigid_velocity(flow: np.ndarray, dt_s: float, row_time_s: float, anchor_row: float, motion: RigidMotion, *,
                   max_change: float = 0.1, constant: np.ndarray | None = None) -> np.ndarray:
    """Effective velocity (px/s) of each pixel along its rigid-scene trajectory (module docstring).

    Parameters
    ----------
    flow : ndarray of shape (H, W, 2)
        Flow from the frame to a neighbour ``dt_s`` away (negative: earlier).
    dt_s, row_time_s, anchor_row : float
    motion : RigidMotion
    max_change : float
        Largest change from the constant velocity, as a fraction of its length (None: no limit).
    constant : ndarray of shape (H, W, 2), optional
        The flow's constant velocity, if the caller has it already
        (:func:`rsfix.rs.scaler.exact_velocity`); computed otherwise.

    Returns
    -------
    ndarray of shape (H, W, 2), float32
        Used like the constant velocity: a pixel's displacement to the anchor instant is
        ``-v (y - a) tau``.  NaN where no constant velocity explains the flow either.
    """
    v = exact_velocity(flow if dt_s > 0 else -flow, abs(dt_s), row_time_s) if constant is None else constant
    if motion.foe is None:
        return v.astype(np.float32)
    h, w = flow.shape[:2]
    gx, gy = pixel_grid(h, w)
    f = flow.astype(np.float64)
    t1 = gy * row_time_s
    tn = dt_s + (gy + f[..., 1]) * row_time_s
    ta = anchor_row * row_time_s
    rot = np.dstack(rotation_flow(gx - (w - 1) / 2, gy - (h - 1) / 2, motion.rotation, motion.focal_px))
    span = (tn - t1)[..., None]
    rest = f - rot * span
    s = np.dstack([gx - motion.foe[0], gy - motion.foe[1]])
    km1 = (rest * s).sum(axis=2) / np.maximum((s * s).sum(axis=2), 1.0)
    normal = rest - s * km1[..., None]
    inv_t = km1 / ((1.0 + km1) * tn - t1)
    inv_t = np.clip(inv_t, -0.5 / abs(dt_s), 0.5 / abs(dt_s))  # time to contact at least two intervals
    eff = rot + s * (inv_t / (1.0 - ta * inv_t))[..., None] + normal / span
    if max_change is not None:
        change = eff - v
        size = np.hypot(change[..., 0], change[..., 1])
        limit = max_change * np.hypot(v[..., 0], v[..., 1])
        eff = v + change * np.minimum(1.0, limit / np.maximum(size, 1e-12))[..., None]
    return np.where(np.isfinite(v), eff, np.nan).astype(np.float32)
