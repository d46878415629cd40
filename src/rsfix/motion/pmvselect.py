"""PMVselect: the paper's robust vote of the window vectors into one global motion."""

from __future__ import annotations

import numpy as np

__all__ = ["pmv_select"]


def pmv_select(vectors: np.ndarray, valid: np.ndarray | None = None) -> tuple[np.ndarray | None, np.ndarray]:
    """Global motion from per-window vectors, as the paper's PMVselect.

    Parameters
    ----------
    vectors : ndarray of shape (K, 2)
        ``(dx, dy)`` per window.
    valid : ndarray of shape (K,), bool, optional
        Windows that may vote (default: all).

    Returns
    -------
    global_motion : ndarray of shape (2,) or None
        Median x and median y of the kept vectors; ``None`` when no window is
        valid ("no reliable motion", never a silent zero).
    kept : ndarray of shape (K,), bool
        The windows that took part in the median.

    Notes
    -----
    The vectors are put in polar form (angle, length).  With at least five
    valid vectors, the vectors of minimum and maximum angle are dropped, then,
    of the rest, those of minimum and maximum length; the global motion is the
    median x and median y of what remains (12 of 16 in the paper).  With three
    or four valid vectors only the minimum and maximum length are dropped; with
    one or two, the median (mean) of those is taken.

    Angles are measured relative to the direction of the component-wise median
    of the valid vectors, wrapped to (-pi, pi].  This equals the paper's rule
    whenever the vectors do not straddle the +-pi cut of ``atan2`` and keeps it
    meaningful when they do (motion to the left).

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[1.0, 0], [1.1, 0.1], [0.9, -0.1], [1, 0], [5, 5], [1.05, 0]])
    >>> g, kept = pmv_select(v)
    >>> g.round(3).tolist()
    [1.025, 0.0]
    """
    vectors = np.asarray(vectors, dtype=np.float64).reshape(-1, 2)
    valid = np.ones(len(vectors), bool) if valid is None else np.asarray(valid, bool).copy()
    valid &= np.isfinite(vectors).all(axis=1)
    idx = np.flatnonzero(valid)
    kept = np.zeros(len(vectors), bool)
    if idx.size == 0:
        return None, kept
    v = vectors[idx]
    keep = _trimmed(*_polar(v))
    kept[idx[keep]] = True
    return np.median(v[keep], axis=0), kept


def _polar(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each vector's angle from the direction of their component-wise median (``(1, 0)`` if that is zero), in
    (-pi, pi], and its length."""
    ref = np.median(v, axis=0)
    if not ref.any():
        ref = np.array([1.0, 0.0])
    angle = np.arctan2(ref[0] * v[:, 1] - ref[1] * v[:, 0], ref[0] * v[:, 0] + ref[1] * v[:, 1])
    return angle, np.hypot(v[:, 0], v[:, 1])


def _trimmed(angle: np.ndarray, length: np.ndarray) -> np.ndarray:
    """The vectors kept: from five on, without those of minimum and maximum angle; from three on, then also
    without those of minimum and maximum length among the rest."""
    keep = np.ones(len(angle), bool)
    if len(angle) >= 5:
        keep[np.argmin(angle)] = False
        keep[np.argmax(np.where(keep, angle, -np.inf))] = False
    if len(angle) >= 3:
        rest = np.flatnonzero(keep)
        keep[rest[np.argmin(length[rest])]] = False
        rest = np.flatnonzero(keep)
        keep[rest[np.argmax(length[rest])]] = False
    return keep
