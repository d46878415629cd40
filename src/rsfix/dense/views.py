"""Blending a corrected frame with its neighbours' views of the same scene points.

Two uses (:func:`view_fractions`): where the frame's own source lies outside it (the scene
there was out of view when those rows were read), the neighbour that saw it supplies the
pixel; and, with ``agreement_levels`` (``balanced`` and ``best``), elsewhere each neighbour's
view is averaged in, weighted by how well it agrees with the frame's own view (two
observations of one point halve the noise where the flow is right; the weight drops where
they disagree).  With ``phase_strength`` (the presets: 0.8) every view's weight is also multiplied by
its :func:`phase_weight`: a view read on its pixels is not blurred by the interpolation, one read half-way
between them is the most, so of two views that agree the sharper counts more and the average no longer
washes the detail out.  Measurements: ``docs/log/design-notes.md``, ``docs/sharpness.md``.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..image.frame import Frame
from ..image.sampling import outside, sample_points

__all__ = ["STRIP_ROWS", "phase_weight", "view_weight", "view_fractions", "blend_fractions", "combine_views"]


#: Rows of the per-pixel weights computed at a time: a strip's temporaries stay in the CPU's cache, which makes
#: the weights about twice as fast as whole-frame arrays at 1080p (the same numbers, pixel for pixel).
STRIP_ROWS = 64


def _strips(height: int) -> list[slice]:
    return [slice(r, min(r + STRIP_ROWS, height)) for r in range(0, height, STRIP_ROWS)]


def _weight(d, levels: float, floor_levels: float):
    """``exp(-(d / levels)**2)``, times ``1 - exp(-(d / floor_levels)**2)`` with a floor."""
    w = np.exp(-(d / np.float32(levels)) ** 2)
    if floor_levels:
        w *= 1 - np.exp(-(d / np.float32(floor_levels)) ** 2)
    return w.astype(np.float32)


def _agreement(luma: np.ndarray, own_luma: np.ndarray, levels: float, floor_levels: float = 0.0,
               table: np.ndarray | None = None) -> np.ndarray:
    """A neighbour's weight from d, the luma difference of its view and the own one (:func:`view_fractions`);
    8-bit lumas through ``table``, the weights of the 256 d (made here if not given)."""
    if luma.dtype == np.uint8 and own_luma.dtype == np.uint8:
        if table is None:
            table = _weight(np.arange(256, dtype=np.float32), levels, floor_levels)
        return cv2.LUT(cv2.absdiff(luma, own_luma), table)
    return _weight(np.abs(luma.astype(np.float32) - own_luma.astype(np.float32)), levels, floor_levels)


def phase_weight(map_x: np.ndarray, map_y: np.ndarray, strength: float) -> np.ndarray:
    """How little interpolation blurs each sample of a map: per axis ``1 - strength * 4 f (1 - f)`` with f the
    position's fraction of a pixel (1 on a pixel, ``1 - strength`` half-way between two), multiplied; float32."""
    out = None
    for m in (map_x, map_y):  # in place, as 1 - s + 4 s (f - 1/2)^2: 2.4x faster than the formula as written
        f = np.floor(m)
        np.subtract(m, f, out=f)
        f -= np.float32(0.5)
        np.multiply(f, f, out=f)
        f *= np.float32(4.0 * strength)
        f += np.float32(1.0 - strength)
        out = f if out is None else cv2.multiply(out, f, dst=out)
    return out.astype(np.float32, copy=False)


def view_weight(map_x: np.ndarray, map_y: np.ndarray, strength: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A view's pixels whose source is inside the frame (bool, ``~outside``) and its base weight: that as 0 or 1,
    times the :func:`phase_weight` of ``strength`` (> 0; float32); strip by strip (:data:`STRIP_ROWS`)."""
    h, w = map_x.shape
    inside, base = np.empty((h, w), bool), np.empty((h, w), np.float32)
    for r in _strips(h):
        mx, my = map_x[r], map_y[r]
        np.logical_not(outside(mx, my, (h, w)), out=inside[r])
        if strength > 0:
            np.multiply(phase_weight(mx, my, strength), inside[r], out=base[r])
        else:
            base[r] = inside[r]
    return inside, base


def view_fractions(own_luma: np.ndarray, own_map, views, agreement_levels: float | None, *,
                   inside=None, phases=None, floor_levels: float = 0.0) -> list[np.ndarray]:
    """How much of each neighbour's view goes into each corrected pixel.

    The frame's own view has weight 1 where its source is inside the frame (0 outside: that
    content had left the frame).  Neighbour k's view has weight 0 where its source is outside,
    1 where the frame's own view is missing, and elsewhere ``exp(-(d / agreement_levels)**2)``
    with d the luma difference of the two views in 8-bit levels (0 with
    ``agreement_levels=None``: neighbours only fill what the frame missed).  The result is the
    weighted mean of the views; where no view saw the point, the own view (border policy).

    Parameters
    ----------
    own_luma : ndarray (H, W)
        Luma of the frame's own corrected view.
    own_map : (map_x, map_y)
        Not needed (None) with ``inside``.
    views : sequence of (luma, (map_x, map_y))
        Each neighbour's view of the corrected pixels and its map (None with ``inside``).
    agreement_levels : float or None
    inside : (ndarray, list of ndarray), optional
        The own map's and each view's map's pixels inside the frame, if the caller has them.
    phases : (ndarray, list of ndarray), optional
        The own view's and each view's :func:`phase_weight`: every weight is multiplied by its view's, so of two
        views that agree the one sampled nearer its pixels (the less blurred) counts more.
    floor_levels : float
        With ``agreement_levels``: each neighbour's weight is also multiplied by ``1 - exp(-(d / floor_levels)**2)``,
        so a view that agrees with the own one to within about that is hardly averaged in (it would lower the noise a
        little and blur the detail by its sampling phase): the views are blended where they disagree; 0: not.

    Returns
    -------
    list of ndarray (H, W) float32
        Fraction k: mix neighbour k's view into the running result with it
        (:func:`rsfix.image.sampling.mix_images`), in order.
    """
    own_in, views_in = inside if inside is not None else (~outside(*own_map), [~outside(*m) for _, m in views])
    own_phase, view_phases = phases if phases is not None else (None, [None] * len(views))
    bases = [np.asarray(m, bool).astype(np.float32) if p is None else p * np.asarray(m, bool)
             for m, p in zip([own_in, *views_in], [own_phase, *view_phases])]
    return blend_fractions(own_luma, [luma for luma, _ in views], np.asarray(own_in, bool), bases, agreement_levels,
                           floor_levels)


def blend_fractions(own_luma: np.ndarray, lumas, own_in: np.ndarray, bases, agreement_levels: float | None,
                    floor_levels: float = 0.0) -> list[np.ndarray]:
    """:func:`view_fractions` from each view's base weight (:func:`view_weight`: the own view's first), strip by
    strip (:data:`STRIP_ROWS`); ``own_in`` the own view's pixels inside the frame (bool)."""
    h, w = own_in.shape
    table = None if agreement_levels is None else \
        _weight(np.arange(256, dtype=np.float32), agreement_levels, floor_levels)
    fractions = [np.empty((h, w), np.float32) for _ in lumas]
    for r in _strips(h):
        missed = ~own_in[r]
        total = bases[0][r].copy()
        for luma, base, frac in zip(lumas, bases[1:], fractions):
            if agreement_levels is None:
                wk = missed.astype(np.float32)
            else:  # in place: a float array less each
                wk = _agreement(luma[r], own_luma[r], agreement_levels, floor_levels, table)
                np.copyto(wk, np.float32(1.0), where=missed)
            wk *= base[r]
            total += wk
            # every weight is >= 0, so total >= wk: where total is 0, so is wk (and the fraction)
            np.divide(wk, np.maximum(total, np.float32(1e-30)), out=frac[r])
    return fractions


def _made(m):
    return m() if callable(m) else m


def combine_views(frame: Frame, maps: list, neighbours, agreement_levels: float | None, sample, fill=None, *,
                  phase_strength: float = 0.0, floor_levels: float = 0.0) -> Frame:
    """The corrected frame from its own view and its neighbours' (:func:`view_fractions`).

    ``maps``: the frame's own source map, then each neighbour's (each a pair of arrays, or a function that
    makes it: :meth:`rsfix.dense.maps.DenseMaps.lazy`), as a list that this empties as it samples: each
    map is made when it is needed and freed once its view and inside mask are (at 4K the three maps are
    200 MB, all held through the blending before); ``neighbours`` the neighbour frames; ``sample(frame, map_x, map_y)``
    samples a frame.  Frames need ``luma`` and ``mix(fraction, other)`` (:class:`rsfix.image.frame.Frame`; an
    image array is a :class:`~rsfix.image.frame.RgbFrame`).  A neighbour that contributes nothing is not sampled
    (when ``agreement_levels`` is None).  ``fill(frame, other, map_at, index, fraction)`` (``Frame.fill``), if
    given, is used when ``agreement_levels`` is None: only the pixels the own view misses are sampled from the
    neighbours, and the neighbours' maps are read there alone (maps with an ``at(x, y)``,
    :class:`rsfix.dense.maps.LazyMap`); the result is the same but for the maps' interpolation (at 1080p the
    pixels are about 0.5 % of the frame).  ``phase_strength`` > 0 weights the blended views by their
    :func:`phase_weight`, ``floor_levels`` > 0 leaves out the views that agree to within it (:func:`view_fractions`).
    With ``agreement_levels`` the views are mixed in by ``Frame.blend`` (one pass, rounded once: within 1 level of
    mixing them in one after the other); the weights are computed in strips (:func:`view_weight`,
    :func:`blend_fractions`).
    """
    if agreement_levels is None and fill is not None:
        return _fill_views(frame, maps, neighbours, sample, fill)
    own_map = _made(maps.pop(0))
    own = sample(frame, *own_map)
    own_in, own_base = view_weight(*own_map, phase_strength)
    del own_map
    views, bases = [], [own_base]
    for neighbour in neighbours:
        nmap = _made(maps.pop(0))
        view_in, base = view_weight(*nmap, phase_strength)
        if agreement_levels is None and (own_in | ~view_in).all():
            continue
        views.append(sample(neighbour, *nmap))
        bases.append(base)
        del nmap
    fractions = blend_fractions(own.luma, [v.luma for v in views], own_in, bases, agreement_levels, floor_levels)
    used = [(view, frac) for view, frac in zip(views, fractions) if frac.any()]
    if agreement_levels is not None and used:  # blended everywhere: one pass per plane, rounded once
        return own.blend([f for _, f in used], [v for v, _ in used])
    out = own  # only the pixels the own view missed: mixed there alone, as the fill path does (the same output)
    for view, frac in used:
        out = out.mix(frac, view)
    return out


def _map_at(m):
    """``(x, y) -> (map_x, map_y)`` at those output pixels: a :class:`~rsfix.dense.maps.LazyMap`'s own, or read
    from arrays (bilinear between pixels)."""
    if hasattr(m, "at"):
        return m.at
    mx, my = _made(m)
    return lambda x, y: (sample_points(mx, x, y), sample_points(my, x, y))


def _fill_views(frame, maps: list, neighbours, sample, fill):
    """:func:`combine_views` without agreement: the own view, and where its source is outside the frame the
    mean of the neighbours' views that see it (the fractions :func:`view_fractions` gives there), sampled at
    those pixels alone."""
    own_map = _made(maps.pop(0))
    h, w = own_map[0].shape
    out = sample(frame, *own_map)
    missing = np.flatnonzero(outside(*own_map))
    del own_map
    total = np.zeros(len(missing), np.float32)
    rows, cols = np.divmod(missing, w)
    for neighbour in neighbours:
        m = maps.pop(0)
        if not len(missing):
            continue
        map_at = _map_at(m)
        px, py = map_at(cols, rows)
        wk = (~outside(px, py, (h, w))).astype(np.float32)
        total += wk
        frac = wk / np.maximum(total, np.float32(1e-30))
        use = frac > 0
        if use.any():
            out = fill(out, neighbour, map_at, missing[use], frac[use])
    return out
