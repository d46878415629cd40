"""Sampling (rsfix.image.sampling): affine and per-pixel inverse maps, and per-pixel mixing.

An inverse map sends each output pixel to the input position it is read from: the identity is exact
for every interpolation (integer positions), and an integer translation is ``np.roll`` wherever the
source lies inside the input.
"""

import numpy as np
import pytest

from helpers import textured

from rsfix.errors import InputError
from rsfix.evaluate.quality import sharpness_kept
from rsfix.sim.demo import sample_image
from rsfix.image.sampling import outside, pixel_grid, remap_image, sample_points, warp_affine, warp_strips

INTERPS = ("nearest", "linear", "cubic", "cubic-clamped", "cubic-phase", "lanczos")
IDENTITY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
IMG = textured((60, 80), seed=4)  # uint8 RGB
DX, DY = 7, -4                    # output (x, y) reads input (x + 7, y - 4)
SHIFT = np.array([[1.0, 0.0, DX], [0.0, 1.0, DY]])
INSIDE = (slice(-DY, None), slice(None, 80 - DX))  # output pixels whose source is inside the input


def _variants():
    """Gray, RGB, one channel kept as 3-D, RGBA, and six channels, in several dtypes."""
    rgba = np.dstack([IMG, np.full(IMG.shape[:2], 255, np.uint8)])
    base = (IMG[..., 0], IMG, IMG[..., :1], rgba, np.dstack([IMG, IMG[..., ::-1]]))
    for dtype in (np.uint8, np.uint16, np.float32, np.float64, np.int32):
        for b in base:
            img = b.astype(dtype)
            yield img * 257 if dtype == np.uint16 else img / 255 if dtype in (np.float32, np.float64) else img


@pytest.mark.parametrize("interp", INTERPS)
def test_warp_affine_identity_is_exact_and_keeps_dtype_and_channels(interp):
    for img in _variants():
        out = warp_affine(img, IDENTITY, interp=interp)
        assert out.dtype == img.dtype and out.shape == img.shape, (img.dtype, img.shape, out.shape)
        assert np.array_equal(out, img), (img.dtype, img.shape)


@pytest.mark.parametrize("interp", INTERPS)
def test_warp_affine_integer_translation_is_a_roll(interp):
    rolled = np.roll(IMG, (-DY, -DX), axis=(0, 1))
    assert np.array_equal(warp_affine(IMG, SHIFT, interp=interp)[INSIDE], rolled[INSIDE])
    six = (np.dstack([IMG, IMG[..., ::-1]]).astype(np.uint16) * 257)  # more channels than OpenCV warps at once
    out = warp_affine(six, SHIFT, interp=interp)
    assert out.dtype == np.uint16 and out.shape == six.shape
    assert np.array_equal(out[INSIDE], np.roll(six, (-DY, -DX), axis=(0, 1))[INSIDE])


def test_warp_affine_constant_border_and_size():
    out = warp_affine(IMG, SHIFT, border="constant", border_value=7)
    assert (out[:-DY] == 7).all() and (out[:, 80 - DX:] == 7).all()  # sources above and right of the input
    assert np.array_equal(out[INSIDE], np.roll(IMG, (-DY, -DX), axis=(0, 1))[INSIDE])
    six = np.dstack([IMG, IMG]).astype(np.uint16)
    out = warp_affine(six, SHIFT, border="constant", border_value=1000)
    assert (out[:-DY] == 1000).all() and (out[:, 80 - DX:] == 1000).all()
    rgba = np.dstack([IMG, np.full(IMG.shape[:2], 255, np.uint8)])
    out = warp_affine(rgba, SHIFT, border="constant")
    assert (out[:-DY] == 0).all() and (out[INSIDE][..., 3] == 255).all()  # outside: transparent
    # replicate: the nearest edge pixel
    out = warp_affine(IMG, SHIFT, border="replicate", interp="nearest")
    assert np.array_equal(out[:-DY, 0], np.repeat(IMG[:1, DX], -DY, axis=0))
    out = warp_affine(IMG, SHIFT, size=(40, 30))
    assert out.shape == (30, 40, 3) and np.array_equal(out[-DY:], IMG[:30 + DY, DX:DX + 40])


def test_bad_names_and_shapes_are_refused():
    for kw in ({"interp": "bicubic"}, {"border": "wrap"}):
        with pytest.raises(InputError, match="unknown"):
            warp_affine(IMG, IDENTITY, **kw)
        with pytest.raises(InputError, match="unknown"):
            remap_image(IMG, *pixel_grid(60, 80), **kw)
    for bad in (np.eye(3), np.array([[1.0, 0.0, np.nan], [0.0, 1.0, 0.0]])):
        with pytest.raises(InputError, match="finite 2x3"):
            warp_affine(IMG, bad)
    with pytest.raises(InputError, match="is not an"):
        warp_affine(np.zeros((2, 3, 4, 5)), IDENTITY)


def test_pixel_grid_is_the_identity_map():
    gx, gy = pixel_grid(3, 4)
    assert gx.dtype == gy.dtype == np.float32 and gx.shape == gy.shape == (3, 4)
    assert gx.tolist() == [[0.0, 1.0, 2.0, 3.0]] * 3 and gy.tolist() == [[0.0] * 4, [1.0] * 4, [2.0] * 4]


@pytest.mark.parametrize("interp", INTERPS)
def test_remap_identity_is_exact(interp):
    """Exact for uint8, uint16, float32 and small integers; float64 is sampled in float32 (relative 6e-8)."""
    for img in _variants():
        if img.ndim == 3 and img.shape[2] > 4 and interp in ("cubic", "cubic-clamped", "cubic-phase", "lanczos"):
            continue  # OpenCV's cubic and Lanczos remaps take at most 4 channels (reported, not tested here)
        out = remap_image(img, *pixel_grid(*img.shape[:2]), interp=interp)
        assert out.dtype == img.dtype and out.shape == img.shape, (img.dtype, img.shape, out.shape)
        if img.dtype == np.float64:
            np.testing.assert_allclose(out, img, rtol=6e-8, atol=0)
        else:
            assert np.array_equal(out, img), (img.dtype, img.shape)


def test_remap_translation_matches_warp_affine():
    gx, gy = pixel_grid(60, 80)
    for interp in INTERPS:
        assert np.array_equal(remap_image(IMG, gx + DX, gy + DY, interp=interp),
                              warp_affine(IMG, SHIFT, interp=interp))
    # half a pixel to the right, linear: the mean of two neighbours (uint8: rounded, within 0.5 levels)
    half = remap_image(IMG, gx + 0.5, gy, interp="linear")
    mean = (IMG[:, :-1].astype(np.float64) + IMG[:, 1:]) / 2
    assert np.abs(half[:, :-1] - mean).max() <= 0.5
    f = IMG.astype(np.float32) / 255
    half = remap_image(f, gx + 0.5, gy, interp="linear")
    assert np.abs(half[:, :-1] - (f[:, :-1] + f[:, 1:]) / 2).max() < 1e-6


def test_outside_is_beyond_the_pixel_edges():
    gx, gy = pixel_grid(3, 4)
    assert not outside(gx, gy).any()
    assert not outside(gx - 0.5, gy + 0.5).any()  # on the outer edge of the border pixels: still inside
    left = outside(gx - 0.51, gy)
    assert left[:, 0].all() and not left[:, 1:].any()
    below = outside(gx, gy + 0.51)
    assert below[-1].all() and not below[:-1].any()
    right, up = outside(gx + 0.51, gy), outside(gx, gy - 0.51)
    assert right[:, -1].all() and not right[:, :-1].any() and up[0].all() and not up[1:].any()


def test_mix_images_keeps_dtype_and_ends():
    from rsfix.image.sampling import mix_images

    a = np.array([[0, 1000], [65535, 7]], np.uint16)
    b = np.array([[10, 0], [0, 8]], np.uint16)
    assert np.array_equal(mix_images(a, b, np.zeros((2, 2), np.float32)), a)
    assert np.array_equal(mix_images(a, b, np.ones((2, 2), np.float32)), b)
    half = mix_images(a, b, np.full((2, 2), 0.5, np.float32))
    assert half.dtype == np.uint16 and half.tolist() == [[5, 500], [32768, 8]]
    img = np.arange(8 * 8 * 3, dtype=np.uint8).reshape(8, 8, 3)
    frac = np.zeros((8, 8), np.float32)
    frac[2, 5] = 0.25  # one pixel: the sparse path must give what the formula gives
    sparse = mix_images(img, 255 - img, frac)
    expect = img.copy()
    expect[2, 5] = np.rint(img[2, 5] + 0.25 * (255.0 - 2 * img[2, 5].astype(np.float32)))
    assert np.array_equal(sparse, expect)
    rgb = np.zeros((2, 2, 3), np.float32)
    assert mix_images(rgb, rgb + 1, np.full((2, 2), 0.25, np.float32)).dtype == np.float32


def _window_range(img: np.ndarray, mx: np.ndarray, my: np.ndarray, border_value=None):
    """The least and greatest of the 2 x 2 pixels around each point (replicated beyond the edges, or
    ``border_value`` there)."""
    h, w = img.shape[:2]
    x0, y0 = np.floor(mx).astype(int), np.floor(my).astype(int)
    vals = []
    for dy in (0, 1):
        for dx in (0, 1):
            x, y = x0 + dx, y0 + dy
            v = img[np.clip(y, 0, h - 1), np.clip(x, 0, w - 1)].astype(np.float64)
            if border_value is not None:
                v[(x < 0) | (x >= w) | (y < 0) | (y >= h)] = border_value
            vals.append(v)
    return np.min(vals, axis=0), np.max(vals, axis=0)


@pytest.mark.parametrize("border", ["replicate", "constant"])
def test_clamped_kernels_stay_within_the_pixels_around_each_point(border):
    """Random points on OpenCV's 1/32-pixel grid (so each point's floor is unambiguous), some beyond the edges:
    cubic overshoots the 2 x 2 range around the point; cubic-clamped and lanczos never do, by remap, affine, bands
    and points."""
    rng = np.random.default_rng(1)
    h, w = IMG.shape[:2]
    mx = (rng.integers(-3 * 32, (w + 2) * 32, (h, w)) / 32).astype(np.float32)
    my = (rng.integers(-3 * 32, (h + 2) * 32, (h, w)) / 32).astype(np.float32)
    value = 7.0 if border == "constant" else None
    kw = dict(border=border, border_value=7.0)
    lo, hi = _window_range(IMG, mx, my, value)
    cubic = remap_image(IMG, mx, my, interp="cubic", **kw)
    assert ((cubic < lo) | (cubic > hi)).mean() > 0.02  # measured 4 %
    for interp in ("cubic-clamped", "lanczos"):
        out = remap_image(IMG, mx, my, interp=interp, **kw)
        assert out.dtype == IMG.dtype and ((out >= lo) & (out <= hi)).all(), interp
        pts = sample_points(IMG, mx.ravel(), my.ravel(), interp=interp, **kw).reshape(IMG.shape)
        assert np.array_equal(pts, out)
    affine = np.array([[1.0, 0.0, 0.25], [0.0, 1.0, -0.5]])  # exact on the grid: every point's floor is clear
    gx, gy = pixel_grid(h, w)
    lo, hi = _window_range(IMG, gx + 0.25, gy - 0.5, value)
    for interp in ("cubic-clamped", "lanczos"):
        out = warp_affine(IMG, affine, interp=interp, **kw)
        assert ((out >= lo) & (out <= hi)).all() and out[h // 2, w // 2].tolist() != [7, 7, 7]
        bands = [(y0, y0 + 20, affine + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, y0]])) for y0 in range(0, h, 20)]
        assert np.array_equal(warp_strips(IMG, bands, interp=interp, **kw), out)
        # OpenCV's own warpAffine and remap differ beside a constant border (raw cubic too); compared inside
        inner = (slice(4, -4), slice(4, -4))  # Lanczos reads 4 pixels away
        assert np.array_equal(remap_image(IMG, gx + 0.25, gy - 0.5, interp=interp, **kw)[inner], out[inner])


def test_a_half_pixel_shift_keeps_more_detail_through_the_sharper_kernels():
    """A photograph moved by half a pixel each way: the share of its Laplacian energy kept rises from linear
    to cubic-clamped to lanczos (measured 0.27, 0.56, 0.70; raw cubic 0.58; docs/sharpness.md)."""
    photo = sample_image()
    gx, gy = pixel_grid(*photo.shape[:2])
    kept = {i: sharpness_kept(remap_image(photo, gx + 0.5, gy + 0.5, interp=i), photo)
            for i in ("linear", "cubic-clamped", "lanczos")}
    assert kept["linear"] < 0.3 and kept["linear"] + 0.25 < kept["cubic-clamped"] < kept["lanczos"] - 0.1, kept


def _unpacked(monkeypatch):
    """The clamped kernels' reference: every plane warped as it is (no column blocks in the channels)."""
    from rsfix.image import sampling

    monkeypatch.setattr(sampling._Packed, "fits", staticmethod(lambda *a: False))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
@pytest.mark.parametrize("border", ["replicate", "constant", "reflect"])
def test_the_packed_sharp_warp_gives_the_plain_warps_output(monkeypatch, dtype, border):
    """A photo plane wide enough to be warped as 4 blocks of columns side by side (:class:`_Packed`), by the
    translation model's affines (shear, row scale, whole and fractional shifts, content leaving at either side)
    and by bands of them: within 1 level of 8 bits of the plain warp, and that at under 1 % of the pixels (the same
    fixed-point points; moving the affine's offset by whole pixels moves an odd rounding), for cubic-clamped and
    lanczos."""
    from rsfix.image import sampling

    gray = (sample_image()[:150, :331].astype(np.float32) @ np.float32([0.299, 0.587, 0.114]))
    plane = gray.astype(dtype) if dtype == np.uint8 else (gray * 257).astype(dtype) if dtype == np.uint16 \
        else gray / np.float32(255)
    level = {np.uint8: 1.0, np.uint16: 257.0, np.float32: 1.0 / 255}[dtype]
    affines = [np.array([[1.0, 0.031, -6.27], [0.0, 0.987, 3.41]]), np.array([[1.0, -0.02, 30.5], [0.0, 1.01, -9.0]]),
               np.array([[1.0, 0.0, -40.0], [0.0, 1.0, 0.0]])]
    kw = dict(border=border, border_value=16.0 * level)
    for interp in ("cubic-clamped", "lanczos"):
        packed = [warp_affine(plane, m, interp=interp, **kw) for m in affines]
        bands = [(y0, min(150, y0 + 32), np.array([[1.0, 0.01 * k, 0.37 * k - 6.1 + 0.05 * y0],
                                                    [0.0, 0.99, 0.99 * y0 + 2.3 - k]]))
                 for k, y0 in enumerate(range(0, 150, 32))]
        packed_bands = warp_strips(plane, bands, interp=interp, **kw)
        assert all(sampling._Packed.fits(plane, [(m, 150)], 331) for m in affines)
        assert sampling._Packed.fits(plane, [(m, y1 - y0) for y0, y1, m in bands], 331)
        with monkeypatch.context() as mp:
            _unpacked(mp)
            plain = [warp_affine(plane, m, interp=interp, **kw) for m in affines]
            plain_bands = warp_strips(plane, bands, interp=interp, **kw)
        for a, b in zip(packed + [packed_bands], plain + [plain_bands]):
            assert a.dtype == plane.dtype and a.shape == plane.shape
            diff = np.abs(a.astype(np.float64) - b) / level
            if dtype == np.float32:  # no rounding to levels: every sum's order differs (measured 0.06 of a level)
                assert diff.max() <= 1.0, (interp, diff.max())
            else:
                assert diff.max() <= 1.0 and (diff > 0).mean() < 0.01, (interp, diff.max())


def test_an_affine_that_turns_or_scales_the_rows_is_warped_as_it_is():
    """Column blocks share a point only where an output row keeps its scale and reads one source row."""
    from rsfix.image import sampling

    plane = np.zeros((40, 300), np.uint8)
    fits = sampling._Packed.fits
    assert fits(plane, [(np.array([[1.0, 0.01, 2.0], [0.0, 1.02, 1.0]]), 40)], 300)
    assert not fits(plane, [(np.array([[1.0, 0.01, 2.0], [0.001, 1.0, 1.0]]), 40)], 300)  # a roll
    assert not fits(plane, [(np.array([[0.95, 0.0, 2.0], [0.0, 0.95, 1.0]]), 40)], 300)  # a zoom
    assert not fits(plane, [(np.eye(2, 3), 40)], 200)  # narrow
    assert not fits(np.zeros((40, 300, 3), np.uint8), [(np.eye(2, 3), 40)], 300)  # channels of its own
