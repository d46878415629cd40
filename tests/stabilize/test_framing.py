"""Framing (rsfix.stabilize.framing): turning frames to the readout direction and back, and the zoom."""

import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.image.sampling import pixel_grid
from rsfix.options import SCANS
from rsfix.stabilize.framing import auto_zoom, zoom_grid, zoom_maps, zoom_matrix
from rsfix.rs.scan import from_scan, to_scan

W, H = 320, 240
# a stored frame whose pixel says where it is: value = 1000 row + column (5 rows, 7 columns, 2 channels)
ROWS, COLS = np.meshgrid(np.arange(5), np.arange(7), indexing="ij")
STORED = np.dstack([1000 * ROWS + COLS, -(1000 * ROWS + COLS)])


@pytest.mark.parametrize("scan", SCANS)
def test_to_and_from_scan_are_inverses(scan):
    turned = to_scan(scan)(STORED)
    assert turned.flags.c_contiguous and turned.shape[2] == 2  # channels stay last
    assert np.array_equal(from_scan(scan)(turned), STORED)
    assert np.array_equal(to_scan(scan)(from_scan(scan)(turned)), turned)
    gray = STORED[..., 0]
    assert np.array_equal(from_scan(scan)(to_scan(scan)(gray)), gray)


@pytest.mark.parametrize("scan, first_line, lines", [
    ("top-to-bottom", STORED[0], 5),
    ("bottom-to-top", STORED[-1], 5),
    ("left-to-right", STORED[:, 0], 7),
    ("right-to-left", STORED[:, -1], 7),
])
def test_rows_become_the_readout_lines(scan, first_line, lines):
    """Row k of the turned frame is the k-th line the sensor read (its pixels in stored top-to-bottom or
    left-to-right order), so the model's rows read top to bottom hold for every sensor."""
    turned = to_scan(scan)(STORED)
    assert turned.shape[0] == lines
    assert np.array_equal(turned[0], first_line)
    line = {"top-to-bottom": lambda k: STORED[k], "bottom-to-top": lambda k: STORED[4 - k],
            "left-to-right": lambda k: STORED[:, k], "right-to-left": lambda k: STORED[:, 6 - k]}[scan]
    for k in range(lines):
        assert np.array_equal(turned[k], line(k))


def test_unknown_scan_is_refused():
    for fn in (to_scan, from_scan):
        with pytest.raises(InputError, match="unknown scan direction 'diagonal'"):
            fn("diagonal")


@pytest.mark.parametrize("zoom", [1.0, 1.25, 2.0])
def test_zoom_matrix_keeps_the_centre_and_scales_by_one_over_zoom(zoom):
    m = zoom_matrix(zoom, W, H)
    c = np.array([(W - 1) / 2, (H - 1) / 2, 1.0])
    np.testing.assert_allclose(m @ c, c, atol=1e-12)
    for q in ([0.0, 0.0], [W - 1.0, 17.0], [3.5, H - 1.0]):
        p = m @ np.array([*q, 1.0])
        np.testing.assert_allclose(p[:2] - c[:2], (np.array(q) - c[:2]) / zoom, atol=1e-12)
    assert m[2].tolist() == [0.0, 0.0, 1.0]
    gx, gy = zoom_grid(zoom, W, H)  # the same map at every pixel, as float32 grids
    x, y = pixel_grid(H, W)
    assert gx.dtype == np.float32 and gx.shape == (H, W)
    np.testing.assert_allclose(gx, m[0, 0] * x + m[0, 2], atol=1e-4)
    np.testing.assert_allclose(gy, m[1, 1] * y + m[1, 2], atol=1e-4)


def test_zoom_maps():
    x, y = pixel_grid(H, W)
    maps = [(x, y), (2 * x + 1, 0.5 * y - 3)]
    same = zoom_maps(maps, None)
    assert len(same) == 2 and all(a is b for pa, pb in zip(same, maps) for a, b in zip(pa, pb))
    # affine maps sampled at the zoom grid are the maps composed with the zoom (linear: within 1e-3 px)
    grid = zoom_grid(1.25, W, H)
    (ax, ay), (bx, by) = zoom_maps(maps, grid)
    np.testing.assert_allclose(ax, grid[0], atol=1e-3)
    np.testing.assert_allclose(ay, grid[1], atol=1e-3)
    np.testing.assert_allclose(bx, 2 * grid[0] + 1, atol=1e-3)
    np.testing.assert_allclose(by, 0.5 * grid[1] - 3, atol=1e-3)


def _corners_inside(affine, zoom) -> bool:
    m = affine @ zoom_matrix(zoom, W, H)
    corners = np.array([[0, 0, 1], [W - 1, 0, 1], [0, H - 1, 1], [W - 1, H - 1, 1]], float)
    p = corners @ m.T
    return bool((p[:, 0] >= -1e-6).all() and (p[:, 0] <= W - 1 + 1e-6).all()
                and (p[:, 1] >= -1e-6).all() and (p[:, 1] <= H - 1 + 1e-6).all())


def test_auto_zoom():
    identity = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert auto_zoom([identity], W, H) == 1.0
    assert auto_zoom([], W, H) == 1.0
    sheared = np.array([[1.0, 0.1, -12.0], [0.0, 1.05, -6.0]])  # a correction's shear and stretch
    other = np.array([[1.0, -0.08, 5.0], [0.02, 0.97, 3.0]])
    for a in (sheared, other):
        z = auto_zoom([a], W, H)
        assert 1.0 < z < 1.3
        assert _corners_inside(a, z)              # every output corner (so every pixel) samples inside
        assert not _corners_inside(a, z - 1e-6)   # and it is the smallest such zoom
    both = auto_zoom([sheared, other], W, H)
    assert both == pytest.approx(max(auto_zoom([sheared], W, H), auto_zoom([other], W, H)), abs=1e-9)
    assert _corners_inside(sheared, both) and _corners_inside(other, both)
    away = np.array([[1.0, 0.0, 400.0], [0.0, 1.0, 0.0]])  # samples entirely right of the input
    assert auto_zoom([away], W, H) == 4.0 and auto_zoom([away], W, H, max_zoom=2.5) == 2.5
