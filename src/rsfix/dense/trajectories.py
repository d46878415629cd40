"""How a pixel moves between its row's instant and the anchor's: the own view's effective velocity.

By default (``constant``) with its constant velocity.  ``rigid``: along the path a static scene
takes for a camera moving at constant 3D velocity (:mod:`rsfix.dense.rigid`).  ``accelerating``
(a neighbour before and one after: video): with a velocity that changes linearly in time,
measured from the two flows.  Only the own view's map changes; the neighbours' views stay where
their flows put them (:mod:`rsfix.dense.maps`).  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..image.sampling import outside, pixel_grid
from .rigid import fit_rigid_motion, rigid_velocity
from .velocity import finite_vectors, flow_velocities

__all__ = ["both_sides", "check_both_sides", "rigid_change", "accelerating_velocity"]


def both_sides(dts) -> bool:
    """Whether neighbours ``dts`` (s, negative: earlier) include one before the frame and one after it."""
    return bool(dts) and min(dts) < 0 < max(dts)


def check_both_sides(trajectory: str, two_sided: bool) -> None:
    """Refuse ``accelerating`` and ``path`` unless the frame has a neighbour before and one after it
    (``two_sided``)."""
    if trajectory == "path" and not two_sided:
        raise InputError("trajectory 'path' fits the camera's path over many frames: it works on video")
    if trajectory == "accelerating" and not two_sided:
        raise InputError("trajectory 'accelerating' measures how the motion changes from the frame before to "
                         "the frame after: it works on video; for a still or a pair use auto (the default), constant "
                         "or rigid (rigid only where the still is its own second preview frame)")


def rigid_change(flows, velocity: np.ndarray, reliable: np.ndarray, row_time_s: float, anchor_row: float,
                 luma: np.ndarray, focal_px: float | None = None, *, constants=None) -> np.ndarray:
    """The rigid-scene trajectories' effective velocity for the own view's map.

    ``velocity`` and ``reliable`` are the :class:`~rsfix.dense.velocity.VelocityField` of ``flows``.
    The rigid motion is fitted once to ``velocity`` (:func:`rsfix.dense.rigid.fit_rigid_motion`);
    for each neighbour the change from its constant velocity is taken where that is reliable;
    the changes are averaged over the neighbours and added to ``velocity`` (no change where
    nothing was reliable: the filled velocity is already a guess).  ``focal_px``: the lens's
    focal length in pixels, if known.  ``constants``: :func:`flow_velocities` of ``flows``, if the
    caller has them.
    """
    if constants is None:
        constants = flow_velocities(flows, row_time_s)
    h, w = velocity.shape[:2]
    gx, gy = pixel_grid(h, w)
    # one fit per frame, on its velocity where reliable and seen by every neighbour (no match elsewhere)
    seen = reliable.copy()
    for n in flows:
        seen &= ~outside(gx + n.flow[..., 0], gy + n.flow[..., 1])
    motion = fit_rigid_motion(np.where(seen[..., None], velocity, np.nan), luma, flows[0].dt_s, focal_px=focal_px)
    change = np.zeros(velocity.shape, np.float32)
    count = np.zeros((h, w), np.float32)
    for n, v in zip(flows, constants):
        ok = reliable & finite_vectors(v)
        d = rigid_velocity(n.flow, n.dt_s, row_time_s, anchor_row, motion, constant=v) - v
        change += np.where(ok[..., None], d, 0)
        count += ok
    return (velocity + change / np.maximum(count, 1)[..., None]).astype(np.float32)


def accelerating_velocity(flows, velocity: np.ndarray, row_time_s: float, anchor_row: float, *,
                          constants=None, usable=None) -> np.ndarray:
    """The effective velocity for the own view's map when each pixel's velocity changes linearly in time.

    A flow's constant velocity is the pixel's mean velocity over the interval between its two
    sightings: for the flow to the frame ``dt_b`` earlier, ``L_b = |dt_b| + d_y tau`` long (``d`` the
    displacement from the earlier sighting) and ending at the pixel's row instant ``t1``; for the
    one ``dt_f`` later, ``L_f`` long and starting at ``t1``.  With a velocity linear in time these
    are its values at ``t1 - L_b / 2`` and ``t1 + L_f / 2``, and the mean over the interval the
    correction spans, from ``t1`` to the anchor's instant ``ta``, is its value at ``(t1 + ta) / 2``:
    ``v = v_b + (v_f - v_b) ((ta - t1) / 2 + L_b / 2) / ((L_b + L_f) / 2)``.  Exact for a uniformly
    accelerating motion; with constant motion it is the constant velocity.  Where the nearest
    earlier and the nearest later flow are not both usable (``usable``: a mask per flow, default
    all; and finite), and for a frame without neighbours on both sides, ``velocity`` is kept.

    Parameters
    ----------
    flows : sequence of NeighbourFlow
    velocity : ndarray of shape (H, W, 2)
        The frame's constant-velocity field.
    row_time_s, anchor_row : float
    constants, usable : sequence of ndarray, optional
        :func:`flow_velocities` of ``flows`` and a usable-pixel mask per flow.
    """
    constants = flow_velocities(flows, row_time_s) if constants is None else constants
    earlier = [k for k, n in enumerate(flows) if n.dt_s < 0]
    later = [k for k, n in enumerate(flows) if n.dt_s > 0]
    if not earlier or not later:
        return velocity
    b = max(earlier, key=lambda k: flows[k].dt_s)
    f = min(later, key=lambda k: flows[k].dt_s)
    nb, nf = flows[b], flows[f]
    vb, vf = constants[b], constants[f]
    h, w = velocity.shape[:2]
    tau = float(row_time_s)
    y = np.arange(h, dtype=np.float32)[:, None]
    lb = abs(nb.dt_s) - nb.flow[..., 1] * tau  # the displacement from the earlier sighting is -flow
    lf = abs(nf.dt_s) + nf.flow[..., 1] * tau
    frac = ((anchor_row - y) * tau / 2 + lb / 2) / np.maximum((lb + lf) / 2, 1e-12)
    out = vb + (vf - vb) * frac[..., None]
    finite = np.isfinite(out)
    ok = finite[..., 0] & finite[..., 1]
    if usable is not None:
        ok &= usable[b] & usable[f]
    return (out if ok.all() else np.where(ok[..., None], out, velocity)).astype(np.float32, copy=False)
