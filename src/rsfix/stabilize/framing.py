"""Framing of the output: the sensor's scan direction and a zoom that hides undefined borders.

Frames are turned so that their readout lines are rows read top to bottom
(``docs/conventions.md``), corrected, and turned back.  A zoom ``z`` about the
centre maps an output pixel q to ``c + (q - c) / z`` of the corrected image;
:func:`auto_zoom` finds the smallest that keeps every output pixel sampled from
inside the input, for every frame's affine map; :func:`dynamic_zoom` one per frame,
smoothed in time; :func:`crop_room` how far a stabilised frame may move within a crop.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..image.sampling import pixel_grid

__all__ = ["zoom_matrix", "zoom_grid", "zoom_maps", "auto_zoom", "shift_matrix", "turn_matrix", "Framing", "frame_zoom", "dynamic_zoom", "CropRoom", "crop_room", "ZOOM_SMOOTH_S", "ROLL_SHARE"]

#: The dynamic zoom's smoothing: a Gaussian of this many seconds (standard deviation).
ZOOM_SMOOTH_S = 0.5
#: The share of the crop's room the L1 path's roll may use (the shift has the rest, and all of it without a roll).
ROLL_SHARE = 0.5


def zoom_grid(zoom: float, width: int, height: int):
    """``(x, y)`` float32 grids: where each output pixel lies in the corrected image (for remapping maps)."""
    m = zoom_matrix(zoom, width, height)
    gx, gy = pixel_grid(height, width)
    return (m[0, 0] * gx + m[0, 2]).astype(np.float32), (m[1, 1] * gy + m[1, 2]).astype(np.float32)


def shift_matrix(shift_px) -> np.ndarray:
    """3 x 3 map from an output pixel x to the corrected image's ``x + shift`` (stabilisation)."""
    return np.array([[1.0, 0.0, float(shift_px[0])], [0.0, 1.0, float(shift_px[1])], [0.0, 0.0, 1.0]])


def turn_matrix(angle_rad: float, width: int, height: int) -> np.ndarray:
    """3 x 3 map from an output pixel p to the corrected image's ``c + R (p - c)`` about the centre c, with
    ``R = [[cos, sin], [-sin, cos]]`` of ``angle_rad`` (the content's roll, ``docs/conventions.md``)."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    co, si = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[co, si, cx - co * cx - si * cy], [-si, co, cy + si * cx - co * cy], [0.0, 0.0, 1.0]])


class Framing:
    """Where each output pixel of frame k lies in its corrected image: a zoom about the centre (``zoom``, or
    each frame's ``zooms`` (K,)), then the frame's stabilising turn about the centre (``turns_rad`` (K,), or
    None) and shift (``shifts_px`` (K, 2), or None)."""

    def __init__(self, zoom: float, width: int, height: int, shifts_px=None, turns_rad=None, zooms=None) -> None:
        self.zoom, self.width, self.height = float(zoom), int(width), int(height)
        self.shifts = None if shifts_px is None else np.asarray(shifts_px, np.float64)
        self.turns = None if turns_rad is None else np.asarray(turns_rad, np.float64)
        self.zooms = None if zooms is None else np.asarray(zooms, np.float64)
        self._zoomed = zoom_grid(zoom, width, height) if zoom != 1.0 and zooms is None else None

    def zoom_at(self, index: int) -> float:
        """Frame ``index``'s zoom (beyond the per-frame zooms: the fixed ``zoom``)."""
        if self.zooms is None or index >= len(self.zooms):
            return self.zoom
        return float(self.zooms[index])

    def shift(self, index: int) -> np.ndarray:
        if self.shifts is None or index >= len(self.shifts):
            return np.zeros(2)
        return self.shifts[index]

    def turn(self, index: int) -> float:
        if self.turns is None or index >= len(self.turns):
            return 0.0
        return float(self.turns[index])

    def motion_matrix(self, index: int) -> np.ndarray:
        """The stabilising motion alone (no zoom): output pixel -> corrected image."""
        m = shift_matrix(self.shift(index))
        a = self.turn(index)
        return m if a == 0.0 else m @ turn_matrix(a, self.width, self.height)

    def matrix(self, index: int) -> np.ndarray:
        """For an affine warp: output pixel -> corrected image."""
        return self.motion_matrix(index) @ zoom_matrix(self.zoom_at(index), self.width, self.height)

    def grid(self, index: int):
        """For remapping per-pixel maps (:func:`zoom_maps`); None where nothing moves."""
        c = self.shift(index)
        if self.turn(index) != 0.0 or self.zooms is not None:
            m = self.matrix(index)
            gx, gy = pixel_grid(self.height, self.width)
            return ((m[0, 0] * gx + m[0, 1] * gy + m[0, 2]).astype(np.float32),
                    (m[1, 0] * gx + m[1, 1] * gy + m[1, 2]).astype(np.float32))
        if not c.any():
            return self._zoomed
        if self._zoomed is None:
            gx, gy = pixel_grid(self.height, self.width)
            return (gx + np.float32(c[0])).astype(np.float32), (gy + np.float32(c[1])).astype(np.float32)
        return self._zoomed[0] + np.float32(c[0]), self._zoomed[1] + np.float32(c[1])


def zoom_maps(maps, grid):
    """Source maps ``[(map_x, map_y), ...]`` sampled at a :func:`zoom_grid` (None: unchanged)."""
    if grid is None:
        return list(maps)
    return [tuple(cv2.remap(m, *grid, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for m in pair)
            for pair in maps]


def zoom_matrix(zoom: float, width: int, height: int) -> np.ndarray:
    """3 x 3 map from an output pixel to the corrected image, zooming by ``zoom`` about the centre."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    s = 1.0 / zoom
    return np.array([[s, 0.0, cx * (1 - s)], [0.0, s, cy * (1 - s)], [0.0, 0.0, 1.0]])


def _inside(affine, zoom: float, width: int, height: int) -> bool:
    """``affine`` (2 x 3 or 3 x 3), or a function ``(x, y) -> (x', y')`` of output pixels, samples only inside
    the input at ``zoom`` (checked at the corners, and for a function along the edges too)."""
    if callable(affine):
        n = 9
        xs, ys = np.linspace(0, width - 1, n), np.linspace(0, height - 1, n)
        edge = np.concatenate([np.column_stack([xs, np.zeros(n)]), np.column_stack([xs, np.full(n, height - 1.0)]),
                               np.column_stack([np.zeros(n), ys]), np.column_stack([np.full(n, width - 1.0), ys])])
        z = zoom_matrix(zoom, width, height)
        p = np.column_stack(affine(z[0, 0] * edge[:, 0] + z[0, 2], z[1, 1] * edge[:, 1] + z[1, 2]))
    else:
        m = affine @ zoom_matrix(zoom, width, height)
        corners = np.array([[0, 0, 1], [width - 1, 0, 1], [0, height - 1, 1], [width - 1, height - 1, 1]], float)
        p = corners @ m.T
    eps = 1e-6
    return bool((p[:, 0] >= -eps).all() and (p[:, 0] <= width - 1 + eps).all()
                and (p[:, 1] >= -eps).all() and (p[:, 1] <= height - 1 + eps).all())


def frame_zoom(affine, width: int, height: int, *, low: float = 1.0, max_zoom: float = 4.0) -> float:
    """Smallest zoom from ``low`` to ``max_zoom`` for which one frame's corrected output samples only inside the
    input (``affine``: as for :func:`auto_zoom`; ``max_zoom`` where none does)."""
    if _inside(affine, low, width, height):
        return low
    lo, hi = low, max_zoom
    if not _inside(affine, hi, width, height):
        return max_zoom
    while hi - lo > 1e-9 * hi:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if _inside(affine, mid, width, height) else (mid, hi)
    return hi


def auto_zoom(affines, width: int, height: int, *, max_zoom: float = 4.0) -> float:
    """Smallest zoom >= 1 for which every frame's corrected output samples only inside the input (``affines``:
    per frame, the map from a corrected pixel to the input's, as a matrix or a function, :func:`_inside`)."""
    z = 1.0
    for a in affines:
        z = frame_zoom(a, width, height, low=z, max_zoom=max_zoom)
        if z >= max_zoom:
            return max_zoom
    return z


def _shots(n: int, shot_starts) -> list[tuple[int, int]]:
    cuts = sorted({0, n, *[int(i) for i in shot_starts if 0 < int(i) < n]})
    return list(zip(cuts, cuts[1:]))


def dynamic_zoom(affines, width: int, height: int, smooth_frames: float, shot_starts=(), *,
                 max_zoom: float = 4.0) -> np.ndarray:
    """A zoom per frame (K,) that hides each frame's undefined borders and changes slowly.

    Parameters
    ----------
    affines : sequence of K maps
        As for :func:`auto_zoom`, each frame's.
    smooth_frames : float
        The Gaussian's standard deviation, in frames.
    shot_starts : frames that start a new shot (the zoom restarts there).

    Notes
    -----
    Each frame's smallest zoom ``n_k`` (:func:`frame_zoom`) is raised to the largest within ``r = 2 sigma``
    frames (a running maximum) and then averaged with the Gaussian's weights over the same ``r`` (normalised
    within the shot): every frame averaged into ``z_k`` holds at least ``n_k``, so ``z_k >= n_k`` and
    ``z_k <= max n <= max_zoom``; the change per frame is at most ``(max - min) * 2 g(0) / sum g``, about
    ``0.8 / sigma`` of the range.  A frame whose zoom peaks is zoomed in from ``2 sigma`` before it.
    """
    need = np.array([frame_zoom(a, width, height, max_zoom=max_zoom) for a in affines])
    out = need.copy()
    r = int(np.ceil(2 * smooth_frames))
    if r < 1:
        return out
    g = np.exp(-0.5 * (np.arange(-r, r + 1) / smooth_frames) ** 2)
    for a, b in _shots(len(need), shot_starts):
        n = need[a:b]
        pad = np.concatenate([np.full(r, -np.inf), n, np.full(r, -np.inf)])
        peak = np.max(np.lib.stride_tricks.sliding_window_view(pad, 2 * r + 1), axis=1)
        inside = np.concatenate([np.zeros(r), np.ones(len(n)), np.zeros(r)])
        val = np.concatenate([np.zeros(r), peak, np.zeros(r)])
        out[a:b] = np.convolve(val, g, mode="valid") / np.convolve(inside, g, mode="valid")
    return np.minimum(np.maximum(out, need), max_zoom)


@dataclass(frozen=True)
class CropRoom:
    """How far each stabilised frame may move within a crop, for the L1 path (:mod:`rsfix.stabilize.l1`).

    ``out_half_px`` (a, b): the output's half-width and half-height in the corrected image at the crop's zoom;
    ``free_half_px`` (K, 2): per frame, those of the largest centred rectangle whose every pixel the
    correction samples from inside the input (at the frame's own smallest zoom, :func:`frame_zoom`).  A frame
    turned by ``theta`` and shifted by ``c`` shows a rectangle inside that one when
    ``|c_x| + a cos(theta) + b |sin(theta)| <= A`` and ``|c_y| + a |sin(theta)| + b cos(theta) <= B``: then the
    crop's zoom hides its borders."""

    out_half_px: tuple[float, float]
    free_half_px: np.ndarray

    def roll_margin_rad(self, share: float = ROLL_SHARE) -> np.ndarray:
        """The turn (K,) that leaves each frame ``1 - share`` of its room for the shift (``sin t <= t``)."""
        a, b = self.out_half_px
        room = self.free_half_px - np.array([a, b])
        return np.maximum(share * np.minimum(room[:, 0] / b, room[:, 1] / a), 0.0)

    def shift_margin_px(self, turns_rad=None) -> np.ndarray:
        """The shift (K, 2) each frame may take after its turn (``turns_rad`` (K,), None: none)."""
        a, b = self.out_half_px
        t = np.zeros(len(self.free_half_px)) if turns_rad is None else np.abs(np.asarray(turns_rad, np.float64))
        used = np.column_stack([a * np.cos(t) + b * np.sin(t), a * np.sin(t) + b * np.cos(t)])
        return np.maximum(self.free_half_px - used, 0.0)


def crop_room(affines, width: int, height: int, zoom: float) -> CropRoom:
    """The :class:`CropRoom` of frames with corrections ``affines`` (as for :func:`auto_zoom`) in the crop of
    ``zoom``."""
    half = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    own = np.array([frame_zoom(a, width, height, max_zoom=zoom) for a in affines])
    return CropRoom((float(half[0] / zoom), float(half[1] / zoom)), half[None, :] / own[:, None])


#: The weakest smoothing (seconds) :func:`strength_within` goes down to.
MIN_STRENGTH_S = 0.02


def strength_within(strength_s: float, zoom_for, max_zoom: float, rounds: int = 8) -> tuple[float, float]:
    """The strongest smoothing up to ``strength_s`` (seconds) whose zoom ``zoom_for(strength)`` stays within
    ``max_zoom`` (the crop a user was promised), and that zoom: ``strength_s`` itself where it fits, else a
    bisection over ``rounds`` (the zoom grows with the smoothing: a steadier view moves each frame further);
    :data:`MIN_STRENGTH_S` and its zoom where even that needs more."""
    z = zoom_for(strength_s)
    if z <= max_zoom:
        return float(strength_s), z
    lo, hi = MIN_STRENGTH_S, float(strength_s)
    z_lo = zoom_for(lo)
    if z_lo > max_zoom:
        return lo, z_lo
    for _ in range(rounds):
        mid = (lo * hi) ** 0.5  # the strength's scale is a ratio
        z_mid = zoom_for(mid)
        lo, hi, z_lo = (mid, hi, z_mid) if z_mid <= max_zoom else (lo, mid, z_lo)
    return lo, z_lo
