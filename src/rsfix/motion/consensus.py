"""Validity by agreement: the windows' vectors grouped by a smooth motion, one group chosen.

A window's vector counts when it agrees with others, not because its own residual is small (a
blurred frame has large residuals and the right motion; two unrelated frames can give small
ones).  Agreement is with the field of a camera that translates, rolls and moves along its axis: a
similarity flow ``v(p) = t + [[s, -r], [r, s]] (p - c)`` over the window centres p (t the
translation, s the expansion, r the roll), so that a camera driving forward or rolling still
agrees, while a moving object, whose windows jump away from their neighbours, does not (a more
flexible affine field absorbed half-frame objects on the 4 x 4 grid).  A window agrees when its
vector is within :func:`agreement_tolerance` of the field.  Groups are found by exhaustive RANSAC
over window pairs, refined by least squares: the field with the most agreeing windows makes
group 0; the next, among the rest, group 1; and so on.  A group needs :data:`MIN_GROUP` windows
(a similarity field fits any two exactly).  Given the frame's principal point, a group may also be a turning
pinhole's field: the translation growing off-centre as a pan's does, ``t (1 + g x^2) + ...`` with ``g = 1 / f^2``
(:func:`rsfix.rs.rotation.rotation_flow`, fields of view to :data:`MAX_FOV_DEG`), found over every three windows,
and taken where more windows agree with it than with the similarity field (a wide lens's turn moves the edges up to
twice as fast as the centre: the similarity field split them, issue #33); where one translation explains every
window, nothing else is tried.

The chosen group is the camera's (background's) motion: the largest, or, in video, the one
nearest the previous pair's motion when that one is substantial (:func:`choose_group`).  The
largest must hold :data:`MIN_SHARE` of the windows that could be measured and :data:`SPLIT_RATIO`
times as many as any other group, else there is no reliable motion.  Tolerance and share were chosen on the
shared real pairs (``docs/log/design-notes.md``).
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from ..options import MIN_GROUP

__all__ = ["MIN_GROUP", "MIN_SHARE", "SPLIT_RATIO", "agreement_tolerance", "group_windows", "choose_group"]

#: The share of the measurable windows the chosen group must hold.
MIN_SHARE = 0.4
#: How many times larger than the next group the largest must be to be chosen on size alone.
SPLIT_RATIO = 1.5


def agreement_tolerance(width_px: int, length_px) -> np.ndarray:
    """How far a window's vector may be from the field and still agree, in pixels."""
    return max(1.0, 0.004 * width_px) + 0.1 * np.asarray(length_px, np.float64)


def _design(p: np.ndarray) -> np.ndarray:
    """Rows of the linear system ``(vx, vy) = A (tx, ty, s, r)`` at points ``p`` (N, 2): shape (N, 2, 4)."""
    x, y = p[:, 0], p[:, 1]
    one, zero = np.ones(len(p)), np.zeros(len(p))
    return np.stack([np.stack([one, zero, x, -y], -1), np.stack([zero, one, y, x], -1)], 1)


def _agree(pred: np.ndarray, v: np.ndarray, width_px: int) -> tuple[np.ndarray, np.ndarray]:
    err = np.hypot(*(v - pred).transpose(-1, *range(pred.ndim - 1)))
    return err <= agreement_tolerance(width_px, np.hypot(pred[..., 0], pred[..., 1])), err


@lru_cache(maxsize=32)
def _subsets(n: int, m: int) -> np.ndarray:
    return np.array(list(combinations(range(n), m)))


def _best_field(p: np.ndarray, v: np.ndarray, width_px: int, centre=None) -> np.ndarray:
    """The agreeing windows (mask) of the field most of ``v`` agree with: the similarity field's, or, where more
    windows agree with it, a turning pinhole's (:func:`_turning_field`; ``centre``: the principal point)."""
    centre_v = np.median(v, axis=0)
    if (np.hypot(*(v - centre_v).T) <= agreement_tolerance(width_px, np.hypot(*centre_v))).all():
        return np.ones(len(v), bool)  # one translation explains every window
    q = p - p.mean(axis=0)  # about the windows' centre, for conditioning
    inliers = _ransac(_design(q), v, width_px)
    if centre is not None and not inliers.all():
        turning = _turning_field(p - np.asarray(centre, np.float64), v, width_px)
        if turning.sum() > inliers.sum():
            inliers = turning
    return inliers


def _ransac(d: np.ndarray, v: np.ndarray, width_px: int) -> np.ndarray:
    """Exhaustive RANSAC of the similarity field (design ``d``, (N, 2, 4)) over every two windows, refined by least
    squares on the agreeing ones: the mask of the windows that agree with the best (none: no field)."""
    k = d.shape[2]
    pairs = _subsets(len(v), k // 2)
    a = d[pairs].reshape(len(pairs), k, k)                       # k/2 windows, k equations
    ok = np.abs(np.linalg.det(a)) > 1e-9 * np.abs(a).max() ** k
    if not ok.any():
        return np.zeros(len(v), bool)
    params = np.linalg.solve(a[ok], v[pairs[ok]].reshape(-1, k, 1))[..., 0]  # (P, k)
    agree, err = _agree(np.einsum("nck,pk->pnc", d, params), v, width_px)
    best = int(np.argmax(agree.sum(axis=1) - 1e-6 * np.where(agree, err, 0).sum(axis=1)))
    inliers = agree[best]
    for _ in range(3):  # refine on the agreeing windows (least squares)
        fit = np.linalg.lstsq(d[inliers].reshape(-1, k), v[inliers].reshape(-1), rcond=None)[0]
        refined = _agree(np.einsum("nck,k->nc", d, fit), v, width_px)[0]
        if refined.sum() < inliers.sum() or np.array_equal(refined, inliers):
            break
        inliers = refined
    return inliers


def _turning_design(q: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Rows of ``(vx, vy) = A (tx, ty, s, r)`` at points ``q`` (N, 2) from the principal point, for pinholes of
    ``1 / f^2 = g`` (M,) turning (the translation's flow growing off-centre as a pan's and tilt's does:
    :func:`rsfix.rs.rotation.rotation_flow`), moving along their axis and rolling: shape (M, N, 2, 4)."""
    x, y = q[:, 0], q[:, 1]
    g = np.asarray(g, np.float64)[:, None]
    d = np.empty((len(g), len(q), 2, 4))
    d[..., 0, 0], d[..., 0, 1], d[..., 0, 2], d[..., 0, 3] = 1 + g * x * x, g * x * y, x, -y
    d[..., 1, 0], d[..., 1, 1], d[..., 1, 2], d[..., 1, 3] = d[..., 0, 1], 1 + g * y * y, y, x
    return d


def _turning_growth(q: np.ndarray, v: np.ndarray, g_max: float) -> np.ndarray:
    """Each set of windows' ``1 / f^2``: the rotation flow's growth ``(a x^2 + b x y, a x y + b y^2)`` fitted freely
    beside the similarity field to windows ``q`` (M, n, 2) moving at ``v`` (M, n, 2) (three windows: exactly), and
    ``(a, b)`` read as the translation's growth, ``g (t_x, t_y)``, clipped to ``[0, g_max]`` (M,; 0 where three
    windows cannot show it)."""
    x, y = q[..., 0], q[..., 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    d = np.stack([np.stack([one, zero, x, -y, x * x, x * y], -1),
                  np.stack([zero, one, y, x, x * y, y * y], -1)], -2).reshape(len(q), -1, 6)
    if len(q) == 1:
        sol = np.linalg.lstsq(d[0], v[0].reshape(-1), rcond=None)[0][None]
    else:
        sol = np.zeros((len(q), 6))
        ok = np.abs(np.linalg.det(d)) > 1e-9 * np.abs(d).max() ** 6
        sol[ok] = np.linalg.solve(d[ok], v[ok].reshape(int(ok.sum()), -1, 1))[..., 0]
    t2 = sol[:, 0] ** 2 + sol[:, 1] ** 2
    g = (sol[:, 4] * sol[:, 0] + sol[:, 5] * sol[:, 1]) / np.where(t2 > 0, t2, 1.0)
    return np.clip(np.where(t2 > 0, g, 0.0), 0.0, g_max)


def _turning_fit(q: np.ndarray, v: np.ndarray, g: np.ndarray, subsets: np.ndarray) -> np.ndarray:
    """The turning fields (:func:`_turning_design`) of ``1 / f^2 = g`` (M,), each fitted by least squares to its
    windows ``subsets`` (M, n) of ``q`` (N, 2), at every window: shape (M, N, 2)."""
    d = _turning_design(q, g)                                      # (M, N, 2, 4)
    rows = np.take_along_axis(d, subsets[:, :, None, None], axis=1).reshape(len(g), -1, 4)
    rhs = v[subsets].reshape(len(g), -1)
    normal, b = np.einsum("mik,mil->mkl", rows, rows), np.einsum("mik,mi->mk", rows, rhs)[..., None]
    # windows on one line (a column of them) leave the roll and a translation one: the least-norm fit there
    ok = np.abs(np.linalg.det(normal)) > 1e-9 * np.abs(normal).max(axis=(1, 2)) ** 4
    params = np.empty_like(b)
    params[ok] = np.linalg.solve(normal[ok], b[ok])
    params[~ok] = np.linalg.pinv(normal[~ok]) @ b[~ok]
    return np.einsum("mnck,mk->mnc", d, params[..., 0])


def _turning_field(q: np.ndarray, v: np.ndarray, width_px: int) -> np.ndarray:
    """The agreeing windows (mask) of the best field of a turning pinhole (:func:`_turning_design`), fields of view
    to :data:`MAX_FOV_DEG` across ``width_px``, found as :func:`_ransac` over every three windows (the growth of
    their free fit read as a focal length, :func:`_turning_growth`): a wide lens's turn moves the windows at the
    edges up to twice as fast as those at the centre, which no similarity field relates (it splits them)."""
    scale = width_px / 2.0  # pixels in half widths, for conditioning
    q, g_max = q / scale, (2 * np.tan(np.radians(MAX_FOV_DEG) / 2) / width_px) ** 2 * scale ** 2
    triples = _subsets(len(v), 3)
    x, y = q[triples, 0], q[triples, 1]
    # three windows on one line cannot show a growth
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    triples = triples[np.abs(area) > 1e-3]
    if len(triples) == 0:
        return np.zeros(len(v), bool)
    g = _turning_growth(q[triples], v[triples], g_max)
    agree, err = _agree(_turning_fit(q, v, g, triples), v, width_px)
    best = int(np.argmax(agree.sum(axis=1) - 1e-6 * np.where(agree, err, 0).sum(axis=1)))
    inliers = agree[best]
    for _ in range(3):  # refine on the agreeing windows: their growth, then their field with it
        members = np.flatnonzero(inliers)[None]
        g = _turning_growth(q[members], v[members], g_max)
        refined = _agree(_turning_fit(q, v, g, members), v, width_px)[0][0]
        if refined.sum() < inliers.sum() or np.array_equal(refined, inliers):
            break
        inliers = refined
    return inliers


#: The widest field of view (degrees across the frame's width) a turning pinhole's grouping considers.
MAX_FOV_DEG = 150.0


def group_windows(vectors: np.ndarray, centres: np.ndarray, candidates: np.ndarray, width_px: int,
                  centre=None) -> np.ndarray:
    """Group label per window (0 for the largest group, 1 for the next, ...; -1 for none); ``centre``, the
    frame's principal point, lets a turning pinhole's field group them too (module docstring)."""
    v = np.asarray(vectors, np.float64)
    p = np.asarray(centres, np.float64)
    labels = np.full(len(v), -1)
    rest = np.flatnonzero(np.asarray(candidates, bool) & np.isfinite(v).all(axis=1))
    g = 0
    while len(rest) >= MIN_GROUP:
        members = _best_field(p[rest], v[rest], width_px, centre)
        if members.sum() < MIN_GROUP:
            break
        labels[rest[members]] = g
        rest = rest[~members]
        g += 1
    return labels


def choose_group(labels: np.ndarray, vectors: np.ndarray, candidates: int, prefer=None,
                 width_px: int = 320) -> tuple[int | None, str]:
    """The chosen group's label (or None, with the reason) among ``labels`` of :func:`group_windows`.

    ``candidates`` is the number of windows that could be measured.  With ``prefer`` (the previous
    pair's motion, in video), the group whose median is nearest it is chosen when it agrees with
    it and holds at least a quarter of the candidates; otherwise the largest group, which must hold
    :data:`MIN_SHARE` of them and :data:`SPLIT_RATIO` times as many as the next group.
    """
    sizes = np.bincount(labels[labels >= 0]) if (labels >= 0).any() else np.zeros(0, int)
    if len(sizes) == 0:
        return None, f"no {MIN_GROUP} template windows agree on a motion"
    if prefer is not None:
        p = np.asarray(prefer, np.float64)
        dist = [np.hypot(*(np.median(vectors[labels == g], axis=0) - p)) for g in range(len(sizes))]
        g = int(np.argmin(dist))
        if dist[g] <= agreement_tolerance(width_px, np.hypot(*p)) and sizes[g] >= candidates / 4:
            return g, ""
    if sizes[0] < MIN_SHARE * candidates:
        return None, (f"the template windows disagree: the largest group holds {sizes[0]} of the {candidates} "
                      "windows that could be measured")
    if len(sizes) > 1 and sizes[0] < SPLIT_RATIO * sizes[1]:
        return None, (f"the template windows split into groups of {sizes[0]} and {sizes[1]} moving differently "
                      "(a moving object?)")
    return 0, ""
