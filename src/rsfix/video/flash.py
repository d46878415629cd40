"""A flash's frames: their motion measured through the light, and in the dense model their flows from the flow
measured across them.

The light a flash adds (a gain, an offset, clipping) is a monotone change of the levels: the unlit frame beside
it, its levels mapped to the lit frame's by their histograms (:func:`tone_matched`), looks as the lit frame would
have without the motion, and the motion between the two is measured as between any two frames (the pairs through a
flash in the global model: :class:`rsfix.video.temporal.MotionTracker`, :class:`rsfix.video.jello.PathTracker`).

A flash (:class:`rsfix.video.cuts.Boundary`'s ``bridge``) lights one frame or two: no flow is measured to or from
them (brightness constancy fails), so the flow is measured from the frame before the flash to the frame after it
(the bridge; those two frames keep their own side's neighbour: the bridge's flow as their velocity lost up to 11 dB
where its displacement, two frames' worth, went wrong), and each lit frame takes its flows from the bridge's: with the content moving at a
locally constant velocity, a point at q in the frame before is at ``q + a B(q)`` in a lit frame a share ``a`` of
the bridge's interval later (B the bridge's flow), and at ``q + B(q)`` in the frame after.  So at the lit frame's
pixel p, ``q ~ p - a B(p)`` and its flows are ``(1 - a) B(q)`` to the frame after and ``-a B(q)`` to the frame
before.  No view of an unlit frame is blended into a lit one.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from ..dense.velocity import NeighbourFlow

__all__ = ["lit_flows", "tone_matched"]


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


def tone_matched(luma: np.ndarray, like: np.ndarray) -> np.ndarray:
    """``luma`` (uint8) with its levels mapped to those of ``like`` (uint8, the same scene in another light: a flash)
    by matching their histograms: the monotone map that gives each level the level of ``like`` at the same rank
    (a gain, an offset, a gamma and the clipping of the brighter frame are such maps; the content's small motion
    between the two frames barely changes their histograms).

    Examples
    --------
    >>> import numpy as np
    >>> a = np.tile(np.arange(0, 200, dtype=np.uint8), (4, 1))
    >>> lit = np.clip(a * 1.8 + 60, 0, 255).astype(np.uint8)
    >>> int(np.abs(tone_matched(a, lit).astype(int) - lit).max()) <= 1
    True
    """
    src = np.cumsum(np.bincount(luma.ravel(), minlength=256)) / luma.size
    ref = np.cumsum(np.bincount(like.ravel(), minlength=256)) / like.size
    lut = np.searchsorted(ref, src - 1e-9).clip(0, 255).astype(np.uint8)  # the level of like at each level's rank
    return cv2.LUT(luma, lut)
