"""Dense optical flow for the dense model: DIS, after a homography pre-alignment (optionally fused with plain DIS).

Convention (``docs/conventions.md``): a flow ``f`` of shape (H, W, 2),
float32, ``(dx, dy)`` in pixels, measured at every pixel p of the first image:
the content at p is at ``p + f(p)`` in the second.

DIS (Kroeger et al. 2016, ``cv2.DISOpticalFlow``) is fast on a CPU but, being
coarse to fine, loses accuracy on large displacements and rotations.  With
``prealign``, a second candidate is computed: a homography fitted (RANSAC) to
tracked corners warps the second image onto the first, DIS measures only the
remainder ``r``, and the flow is ``f(p) = Hom(p + r(p)) - p``.  Each pixel takes
the candidate whose warped second image matches the first best: the absolute
luma difference summed over a ``fusion_window_px`` box (a local "fusion move"
between two proposals).  Without it, DIS starts from the coarse stage's translation where that is large
(``coarse_start_px``).  Measurements: ``docs/log/design-notes.md``.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from ..image.luma import luma_u8
from ..image.sampling import pixel_grid
from ..motion.coarse import coarse_displacement
from .settings import FlowSettings

__all__ = ["dense_flow", "dense_flow_both", "fit_homography", "plausible_homography",
           "forward_backward_error", "matching_error"]


#: Frames up to this many pixels (640 x 480: every working grid of ``fast`` and ``balanced``) keep their thread's DIS
#: object between calls (:func:`_dis_for`); a kept medium object holds 27 MB at 480 x 270, 36 MB at 640 x 480.
DIS_REUSE_MAX_PX = 640 * 480
#: DIS objects a thread keeps (one per setting, frame size and warm start or not).
DIS_KEPT = 2

_DIS_OBJECTS = threading.local()


def _dis_for(s: FlowSettings, shape: tuple[int, ...], warm: bool = False):
    """A ``cv2.DISOpticalFlow`` with ``s``'s preset and finest scale for frames of ``shape``: one kept per thread,
    setting and frame size (:data:`DIS_KEPT` at most, the oldest dropped; an object given another size can crash
    OpenCV) for frames of at most :data:`DIS_REUSE_MAX_PX` pixels, whose buffers then stay allocated between
    calls: a 480 x 270 DIS medium flow 51 -> 38 ms, the same flow (the object keeps no other state from one call
    to the next); a new one for larger frames.  In video the peak is as before (the two directions' objects were
    alive together during each pair's flows); the backward flow's thread (:func:`_backward_pool`) lives on, and
    with it its object."""
    def made():
        dis = cv2.DISOpticalFlow_create(s.preset)
        if s.finest_scale is not None:
            dis.setFinestScale(s.finest_scale)
        return dis

    if shape[0] * shape[1] > DIS_REUSE_MAX_PX:
        return made()
    kept = getattr(_DIS_OBJECTS, "by_setting", None)
    if kept is None:
        kept = _DIS_OBJECTS.by_setting = {}
    # warm-started calls get objects of their own: once given a first guess, OpenCV's DIS object takes every later
    # call's output buffer as one (its use_input_flow is never reset), and a new buffer holds garbage
    key = (s.preset, s.finest_scale, int(shape[0]), int(shape[1]), bool(warm))
    if key not in kept:
        while len(kept) >= DIS_KEPT:
            kept.pop(next(iter(kept)))
        kept[key] = made()
    return kept[key]


def _dis(a: np.ndarray, b: np.ndarray, s: FlowSettings, init: np.ndarray | None = None) -> np.ndarray:
    dis = _dis_for(s, a.shape, init is not None)
    if init is not None:  # a warm start: DIS takes a flow of the image's size as its first guess
        init = np.array(init, np.float32, order="C")  # and writes its result into it
    # DIS needs continuous buffers; decoded video planes carry line padding
    return dis.calc(np.ascontiguousarray(a), np.ascontiguousarray(b), init)


def fit_homography(a: np.ndarray, b: np.ndarray, *, max_corners: int = 1000,
                   ransac_px: float = 2.0) -> np.ndarray | None:
    """Homography (3x3) taking pixels of luma ``a`` to ``b``, or None when too few corners track.

    Shi-Tomasi corners of ``a``, pyramidal Lucas-Kanade into ``b``, RANSAC.
    """
    pts = cv2.goodFeaturesToTrack(a, max_corners, 0.01, 8)
    if pts is None or len(pts) < 12:
        return None
    nxt, st, _ = cv2.calcOpticalFlowPyrLK(a, b, pts, None, winSize=(21, 21), maxLevel=5)
    ok = st.ravel() == 1
    if ok.sum() < 12:
        return None
    hom, inliers = cv2.findHomography(pts[ok], nxt[ok], cv2.RANSAC, ransac_px)
    if hom is None or inliers is None or inliers.sum() < 12 or not plausible_homography(hom, a.shape):
        return None
    return hom


def plausible_homography(hom: np.ndarray, shape: tuple[int, ...]) -> bool:
    """Whether ``hom`` keeps the frame in front of the camera and moves no corner more than half the frame.

    Between consecutive frames anything else is a degenerate fit (few, clustered
    or mismatched corners), and a pre-alignment with it would mislead DIS.
    """
    h, w = shape[:2]
    corners = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], np.float64)
    p = corners @ np.asarray(hom, np.float64).T
    if not np.isfinite(p).all() or (p[:, 2] <= 1e-6).any():
        return False
    moved = np.hypot(*(p[:, :2] / p[:, 2:] - corners[:, :2]).T)
    return bool(moved.max() <= 0.5 * np.hypot(w, h))


def _prealigned(a: np.ndarray, b: np.ndarray, s: FlowSettings, hom: np.ndarray | None) -> np.ndarray | None:
    if hom is None:
        return None
    h, w = a.shape
    warped = cv2.warpPerspective(b, hom, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                 borderMode=cv2.BORDER_REPLICATE)
    q = _dis(a, warped, s)  # the remainder r, made p + r in place and taken through the homography
    gx, gy = np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32)[:, None]
    q[..., 0] += gx
    q[..., 1] += gy
    m = cv2.perspectiveTransform(q.reshape(-1, 1, 2), hom).reshape(h, w, 2)
    m[..., 0] -= gx
    m[..., 1] -= gy
    return m


def matching_error(a: np.ndarray, b: np.ndarray, f: np.ndarray, window: int) -> np.ndarray:
    """Mean absolute luma difference between ``a`` and ``b`` sampled along the flow ``f`` (a -> b), over a
    ``window`` box around each pixel of ``a`` (8-bit levels)."""
    h, w = a.shape
    gx, gy = pixel_grid(h, w)
    wb = cv2.remap(b, gx + f[..., 0], gy + f[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    e = cv2.absdiff(wb, a).astype(np.float32)
    return cv2.boxFilter(e, -1, (window, window))


def _coarse_start(la: np.ndarray, lb: np.ndarray, s: FlowSettings) -> np.ndarray | None:
    """A uniform flow at the coarse stage's translation, where it moves more than ``s.coarse_start_px``."""
    if s.coarse_start_px is None:
        return None
    c = coarse_displacement(la, lb)
    if not c.matched or np.hypot(*c.displacement_px) <= s.coarse_start_px:
        return None
    return _uniform(la.shape, c.displacement_px)


def _uniform(shape: tuple[int, ...], d) -> np.ndarray:
    """A flow of ``d`` (px) at every pixel of a frame of ``shape``: DIS's first guess."""
    init = np.empty(tuple(shape[:2]) + (2,), np.float32)
    init[..., 0], init[..., 1] = d
    return init


#: A homography whose move of the frame's centre is further than this from the coarse stage's translation (px, or
#: :data:`HOMOGRAPHY_COARSE_SHARE` of it) is suspect: DIS is also run from the coarse translation, and the flow
#: whose warped second frame matches the first better on the whole is kept.  (A fresh case's corners took 20 px a
#: frame down for 10 px up, and the warm starts kept its flow a whole shot: 30 dB where 54 were due; 34 px off.
#: A shared Carla pair's rolling-shutter skew puts its homography 5.2 px, 34 %, from the translation: no gross error.)
HOMOGRAPHY_COARSE_PX = 5.0
HOMOGRAPHY_COARSE_SHARE = 0.5


def _coarse_if_far(la: np.ndarray, lb: np.ndarray, moved: np.ndarray):
    """The coarse stage's match where ``moved`` (a flow's move of the frame, px) is grossly far from its translation
    (:data:`HOMOGRAPHY_COARSE_PX`, :data:`HOMOGRAPHY_COARSE_SHARE`), else None."""
    c = coarse_displacement(la, lb)
    if not c.matched:
        return None
    d = np.asarray(c.displacement_px, np.float64)
    return c if np.hypot(*(moved - d)) > max(HOMOGRAPHY_COARSE_PX, HOMOGRAPHY_COARSE_SHARE * np.hypot(*d)) else None


def _suspect(la: np.ndarray, lb: np.ndarray, hom: np.ndarray):
    """The coarse stage's match where ``hom`` moves the centre far from its translation (else None)."""
    h, w = la.shape
    centre = np.array([[[(w - 1) / 2.0, (h - 1) / 2.0]]], np.float64)
    return _coarse_if_far(la, lb, cv2.perspectiveTransform(centre, np.asarray(hom, np.float64))[0, 0] - centre[0, 0])


def _far_from_coarse(la: np.ndarray, lb: np.ndarray, f: np.ndarray):
    """The coarse stage's match where a warm-started flow ``f``'s median is grossly far from its translation."""
    return _coarse_if_far(la, lb, np.median(f[::8, ::8].reshape(-1, 2), axis=0))


def _better(la: np.ndarray, lb: np.ndarray, s: FlowSettings, f: np.ndarray, coarse) -> np.ndarray:
    """``f``, or DIS started from ``coarse``'s translation where that flow matches better on the whole."""
    if coarse is None:
        return f
    g = _dis(la, lb, s, _uniform(la.shape, coarse.displacement_px))
    k = s.fusion_window_px
    return g if matching_error(la, lb, g, k).mean() < matching_error(la, lb, f, k).mean() else f


def _flow(la: np.ndarray, lb: np.ndarray, s: FlowSettings, hom: np.ndarray | None, init=None) -> np.ndarray:
    g = _prealigned(la, lb, s, hom) if s.prealign else None
    if g is not None and not s.fuse:
        return _better(la, lb, s, g, _suspect(la, lb, hom) if init is None else None)
    warm = init is not None
    if init is None and g is None:  # no homography to align by (none asked, or too few corners): a coarse start
        init = _coarse_start(la, lb, s)
    f = _dis(la, lb, s, init)
    if warm:  # a warm start keeps a wrong flow pair after pair: checked against the coarse translation
        f = _better(la, lb, s, f, _far_from_coarse(la, lb, f))
    if g is not None:
        k = s.fusion_window_px
        use = matching_error(la, lb, g, k) < matching_error(la, lb, f, k)
        f = np.where(use[..., None], g, f)
    return f


def _lumas(a: np.ndarray, b: np.ndarray):
    return np.ascontiguousarray(luma_u8(a)), np.ascontiguousarray(luma_u8(b))


def dense_flow(a: np.ndarray, b: np.ndarray, settings: FlowSettings = FlowSettings()) -> np.ndarray:
    """Flow from image ``a`` to image ``b`` (see the module convention); (H, W, 2) float32.

    Parameters
    ----------
    a, b : ndarray
        Images of the same size (any channels or dtype; luma is used).
    settings : FlowSettings
    """
    la, lb = _lumas(a, b)
    return _flow(la, lb, settings, fit_homography(la, lb) if settings.prealign else None)


#: The thread the backward flow of :func:`dense_flow_both` is measured in, beside the forward one (OpenCV's
#: DIS runs on one core and releases the GIL): made when first used.
_BACKWARD: ThreadPoolExecutor | None = None


def _backward_pool() -> ThreadPoolExecutor:
    global _BACKWARD
    if _BACKWARD is None:
        _BACKWARD = ThreadPoolExecutor(1, thread_name_prefix="rsfix-dis")
    return _BACKWARD


def dense_flow_both(a: np.ndarray, b: np.ndarray, settings: FlowSettings = FlowSettings(), *,
                    init=None, parallel: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The flows ``a -> b`` and ``b -> a`` (for a forward-backward check), sharing one homography fit.

    ``init``: ``(forward, backward)`` flows DIS starts from (video: the previous pair's; a warm start).
    ``parallel``: the backward flow in a thread of its own while the forward one is measured (the same flows).
    """
    la, lb = _lumas(a, b)
    hom = fit_homography(la, lb) if settings.prealign else None
    back = None if hom is None else np.linalg.inv(hom)
    fwd0, bwd0 = (None, None) if init is None else init
    if not parallel:
        return _flow(la, lb, settings, hom, fwd0), _flow(lb, la, settings, back, bwd0)
    backward = _backward_pool().submit(_flow, lb, la, settings, back, bwd0)
    return _flow(la, lb, settings, hom, fwd0), backward.result()


def forward_backward_error(f_ab: np.ndarray, f_ba: np.ndarray) -> np.ndarray:
    """``|f_ab(p) + f_ba(p + f_ab(p))|`` at every pixel p of the first image (px)."""
    h, w = f_ab.shape[:2]
    gx, gy = pixel_grid(h, w)
    back = cv2.remap(f_ba, gx + f_ab[..., 0], gy + f_ab[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.hypot(*(f_ab + back).transpose(2, 0, 1))
