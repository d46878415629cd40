"""Fill-only views sampled at the missing pixels alone (``combine_views(..., fill=...)``, ``Frame.fill``): the same
frame as sampling every neighbour's whole view and mixing it in."""

import numpy as np
import pytest

from rsfix.dense.maps import LazyMap
from rsfix.dense.views import combine_views
from rsfix.dense.working import WorkingGrid
from rsfix.image.frame import RgbFrame, YuvFrame

KW = dict(interp="linear", border="constant")


def _maps(h, w, shifts, level=0, seed=0):
    """Per view: a smooth source map shifted by (dx, dy), on a grid ``level`` halvings below (h, w)."""
    rng = np.random.default_rng(seed)
    grid = WorkingGrid((h, w), level)
    hw, ww = grid.work
    s = 2.0 ** level
    gy, gx = np.mgrid[0:hw, 0:ww].astype(np.float32)
    out = []
    for dx, dy in shifts:
        wob = rng.uniform(-1, 1, 2)
        mx = gx + np.float32(dx / s) + np.float32(wob[0] / s) * np.sin(gy / 7.0).astype(np.float32)
        my = gy + np.float32(dy / s) + np.float32(wob[1] / s) * np.cos(gx / 5.0).astype(np.float32)
        out.append((mx.astype(np.float32), my.astype(np.float32)))
    return grid, out


def _yuv(h, w, sub, seed, alpha=False, bits=8):
    rng = np.random.default_rng(seed)
    sx, sy = sub
    dt = np.uint16 if bits > 8 else np.uint8
    top = (1 << bits) - 1
    y = rng.integers(0, top, (h, w)).astype(dt)
    u = rng.integers(0, top, (-(-h // sy), -(-w // sx))).astype(dt)
    v = rng.integers(0, top, u.shape).astype(dt)
    a = rng.integers(0, top, (h, w)).astype(dt) if alpha else None
    return YuvFrame(y, u, v, 0.0, bit_depth=bits, a=a)


def _both(frame, neighbours, grid, work, sample, fill, lazy):
    def maps():
        return [LazyMap(grid, m) for m in work] if lazy else [grid.upsample(*m) for m in work]
    full = combine_views(frame, maps(), neighbours, None, sample)
    points = combine_views(frame, maps(), neighbours, None, sample, fill)
    return full, points


# own view: content that left at the right and the bottom; neighbours: one sees it, one sees part (both averaged)
SHIFTS = [(7.0, 3.0), (-4.0, -2.0), (3.0, 1.0)]


@pytest.mark.parametrize("size", [(64, 96), (63, 95)])
@pytest.mark.parametrize("sub", [(2, 2), (2, 1), (1, 1)])
@pytest.mark.parametrize("lazy", [False, True])
def test_yuv_fill_is_the_full_mix(size, sub, lazy):
    h, w = size
    grid, work = _maps(h, w, SHIFTS, level=1 if lazy else 0)
    frames = [_yuv(h, w, sub, k, alpha=sub == (1, 1), bits=10 if sub == (2, 1) else 8) for k in range(3)]

    def sample(f, x, y):
        return f.warp_map(x, y, **KW)

    def fill(f, other, map_at, index, fraction):
        return f.fill(other, map_at, index, fraction, **KW)

    full, points = _both(frames[0], frames[1:], grid, work, sample, fill, lazy)
    missing = (full.y != sample(frames[0], *grid.upsample(*work[0])).y).mean()
    assert missing > 0.02  # the test fills something
    for plane in ("y", "u", "v") + (("a",) if sub == (1, 1) else ()):
        a, b = getattr(full, plane).astype(int), getattr(points, plane).astype(int)
        # arrays: the same samples; a working grid's map read at points: within float rounding of its upsampling
        assert np.abs(a - b).max() <= (0 if not lazy else 1), plane
        assert (a != b).mean() <= (0 if not lazy else 0.001), plane


@pytest.mark.parametrize("kind", ["rgb", "view"])
def test_rgb_fill_is_the_full_mix(kind):
    h, w = 48, 80
    grid, work = _maps(h, w, SHIFTS)
    rng = np.random.default_rng(3)
    images = [rng.integers(0, 255, (h, w, 3)).astype(np.uint8) for _ in range(3)]
    def wrap(im):
        return RgbFrame(im, 0.0)

    def sample(f, x, y):
        if kind == "rgb":
            return f.warp_map(x, y, **KW)
        from rsfix.image.sampling import remap_image
        return wrap(remap_image(f.image, x, y, **KW))

    def fill(f, other, map_at, index, fraction):
        return f.fill(other, map_at, index, fraction, **KW)

    full, points = _both(wrap(images[0]), [wrap(i) for i in images[1:]], grid, work, sample, fill, False)
    assert np.array_equal(full.image, points.image)
    assert not np.array_equal(full.image, sample(wrap(images[0]), *work[0]).image)  # something was filled


def test_fill_with_nothing_missing_is_the_own_view():
    h, w = 32, 40
    gy, gx = np.mgrid[0:h, 0:w].astype(np.float32)
    work = [(gx * 0.98 + 0.4, gy * 0.98 + 0.3), (gx + 5, gy)]  # every own source inside
    f = _yuv(h, w, (2, 2), 1)
    calls = []

    def sample(fr, x, y):
        return fr.warp_map(x, y, **KW)

    def fill(*a):
        calls.append(a)

    out = combine_views(f, [m for m in work], [_yuv(h, w, (2, 2), 2)], None, sample, fill)
    assert not calls
    np.testing.assert_array_equal(out.y, sample(f, *work[0]).y)
