"""A flash's frames in the dense model: their flows from the flow measured across them.

A flash (:class:`rsfix.video.cuts.Boundary`'s ``bridge``) lights one frame or two: no flow is measured to or from
them (brightness constancy fails), so the flow is measured from the frame before the flash to the frame after it
(the bridge).  Those two frames are corrected from their own side, as a shot's last or first frame is, and take
the bridge's flow (not its view) only where their own side has no usable flow (:func:`only_where_unseen`: the
content entering the frame on a fast pan) and the bridge stays in the frame and passes the forward-backward check
(:func:`within`).  With the bridge as their other side everywhere it passed, 5 of 16 fresh flash cases lost
0.6-3.7 dB against correcting each side alone (issue #33's measure, seed 802514); filling only, none lost more than
0.24 dB, but against the clip without its flash the median loss rose 1.9 -> 3.2 dB (``docs/evaluation.md``).

Each lit frame takes its flows from the bridge's: with the content moving at a locally constant velocity, a point at
q in the frame before is at ``q + a B(q)`` in a lit frame a share ``a`` of the bridge's interval later (B the
bridge's flow), and at ``q + B(q)`` in the frame after.  So at the lit frame's pixel p, ``q ~ p - a B(p)`` and its
flows are ``(1 - a) B(q)`` to the frame after and ``-a B(q)`` to the frame before.  No view of an unlit frame is
blended into a lit one.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from ..dense.flow import forward_backward_error
from ..dense.settings import DenseSettings
from ..dense.velocity import NeighbourFlow

__all__ = ["lit_flows", "within", "only_where_unseen"]


def lit_flows(bridge: NeighbourFlow, share: float, dt_before_s: float, dt_after_s: float) -> list[NeighbourFlow]:
    """The flows of a lit frame a ``share`` (0..1) of the ``bridge``'s interval after its first frame: to the frame
    before the flash (``dt_before_s`` < 0 away) and to the frame after (``dt_after_s`` > 0), unchecked (module
    docstring).

    Parameters
    ----------
    bridge : NeighbourFlow
        From the frame before the flash to the frame after (its ``flow``, measured at the first's pixels).
    share : float
        The lit frame's time from the first frame over the bridge's interval.
    dt_before_s, dt_after_s : float
        The lit frame's time to the frame before the flash and to the frame after.
    """
    b = bridge.flow
    h, w = b.shape[:2]
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    a = np.float32(share)
    at = cv2.remap(b, gx - a * b[..., 0], gy - a * b[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    plain = replace(bridge, back=None, error=None, back_error=None)
    return [replace(plain, flow=(-a * at).astype(np.float32), dt_s=float(dt_before_s)),
            replace(plain, flow=((1 - a) * at).astype(np.float32), dt_s=float(dt_after_s))]


def within(bridge: NeighbourFlow, settings: DenseSettings) -> NeighbourFlow:
    """``bridge`` with no flow (NaN) where it leaves the frame or fails the forward-backward check (``settings``'
    tolerances): across a flash the content moves two frames' worth or more, and where it left the view the flow
    measured there is no evidence of its velocity, nor the place of its view (the velocity field and the view's
    map then take the frame's own side there)."""
    f = bridge.flow
    h, w = f.shape[:2]
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    x, y = gx + f[..., 0], gy + f[..., 1]
    bad = (x < 0) | (x > w - 1) | (y < 0) | (y > h - 1)
    if bridge.back is not None:
        tol = settings.fb_tolerance_px + settings.fb_tolerance_rel * np.hypot(f[..., 0], f[..., 1])
        bad |= ~(forward_backward_error(f, bridge.back) <= tol)
    return replace(bridge, flow=np.where(bad[..., None], np.float32(np.nan), f).astype(np.float32))


def only_where_unseen(bridge: NeighbourFlow, own: NeighbourFlow, settings: DenseSettings) -> NeighbourFlow:
    """``bridge`` (already :func:`within`) with no flow (NaN) where ``own``, the flow to the frame's neighbour on its
    own side of the flash, is usable (:func:`within` of it: in the frame, through the forward-backward check)."""
    seen = np.isfinite(within(own, settings).flow[..., 0])
    return replace(bridge, flow=np.where(seen[..., None], np.float32(np.nan), bridge.flow).astype(np.float32))
