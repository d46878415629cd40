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
(a similarity field fits any two exactly).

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


def _predict(params: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The fields ``params`` (..., 4) at points ``p`` (N, 2): shape (..., N, 2)."""
    return np.einsum("nck,...k->...nc", _design(p), params)


def _agree(pred: np.ndarray, v: np.ndarray, width_px: int) -> tuple[np.ndarray, np.ndarray]:
    err = np.hypot(*(v - pred).transpose(-1, *range(pred.ndim - 1)))
    return err <= agreement_tolerance(width_px, np.hypot(pred[..., 0], pred[..., 1])), err


@lru_cache(maxsize=32)
def _subsets(n: int, m: int) -> np.ndarray:
    return np.array(list(combinations(range(n), m)))


def _best_field(p: np.ndarray, v: np.ndarray, width_px: int) -> np.ndarray:
    """The agreeing windows (mask) of the field most of ``v`` agree with."""
    centre = np.median(v, axis=0)
    if (np.hypot(*(v - centre).T) <= agreement_tolerance(width_px, np.hypot(*centre))).all():
        return np.ones(len(v), bool)  # one translation explains every window
    q = p - p.mean(axis=0)  # about the windows' centre, for conditioning
    d = _design(q)
    k = d.shape[2]
    pairs = _subsets(len(q), k // 2)
    a = d[pairs].reshape(len(pairs), k, k)                       # k/2 windows, k equations
    ok = np.abs(np.linalg.det(a)) > 1e-9 * np.abs(a).max() ** k
    if not ok.any():
        return np.zeros(len(v), bool)
    params = np.linalg.solve(a[ok], v[pairs[ok]].reshape(-1, k, 1))[..., 0]  # (P, k)
    agree, err = _agree(_predict(params, q), v, width_px)
    best = int(np.argmax(agree.sum(axis=1) - 1e-6 * np.where(agree, err, 0).sum(axis=1)))
    inliers = agree[best]
    for _ in range(3):  # refine on the agreeing windows (least squares)
        fit = np.linalg.lstsq(_design(q[inliers]).reshape(-1, k), v[inliers].reshape(-1), rcond=None)[0]
        refined = _agree(_predict(fit, q), v, width_px)[0]
        if refined.sum() < inliers.sum() or np.array_equal(refined, inliers):
            break
        inliers = refined
    return inliers


def group_windows(vectors: np.ndarray, centres: np.ndarray, candidates: np.ndarray, width_px: int) -> np.ndarray:
    """Group label per window (0 for the largest group, 1 for the next, ...; -1 for none)."""
    v = np.asarray(vectors, np.float64)
    p = np.asarray(centres, np.float64)
    labels = np.full(len(v), -1)
    rest = np.flatnonzero(np.asarray(candidates, bool) & np.isfinite(v).all(axis=1))
    g = 0
    while len(rest) >= MIN_GROUP:
        members = _best_field(p[rest], v[rest], width_px)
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
