"""The sub-frame path with roll (rsfix.path.fit, rsfix.path.bands, rsfix.rs.rotation.TurningRows)."""

import cv2
import numpy as np
import pytest

from helpers import textured
from rsfix.path.bands import measure_bands
from rsfix.path.fit import fit_path, fit_turning
from rsfix.rs.model import row_map
from rsfix.rs.rotation import TurningRows

F = 30.0


def _increments(theta, shift, n_pairs=10, bands=8, h=240):
    """Noise-free bands of a path: (rows, start, end, dx, dy, roll, lever) and the instants they span."""
    rows = (np.arange(bands) + 0.5) * h / bands
    tau = 0.8 / (F * h)
    out = []
    for k in range(n_pairs):
        for r in rows:
            t1, t2 = k / F + r * tau, (k + 1) / F + r * tau
            lever = r - (h - 1) / 2
            d = shift(t2) - shift(t1)
            dth = theta(t2) - theta(t1)
            out.append((r, k / F, (k + 1) / F, d[0] + dth * lever, d[1], dth, lever))
    return np.array(out), tau


def test_a_turning_path_is_recovered_from_the_bands_and_their_halves():
    theta = lambda t: 0.02 * np.sin(2 * np.pi * 6 * t)  # noqa: E731  (a 1.1-degree roll vibration)
    shift = lambda t: np.array([120 * t, 40 * t])  # noqa: E731
    bands, tau = _increments(theta, shift)
    rows, t1, t2 = bands[:, 0], bands[:, 1], bands[:, 2]
    fit = fit_path(t1 + rows * tau, t2 + rows * tau, bands[:, 3:5], F, roll=(bands[:, 6], bands[:, 5], 40.0))
    inner = (fit.times_s > 0.05) & (fit.times_s < 0.3)
    got = fit.roll_rad[inner] - fit.roll_rad[inner].mean()
    want = theta(fit.times_s[inner]) - theta(fit.times_s[inner]).mean()
    assert np.abs(got - want).max() < 0.004  # 20 % of the amplitude, against a smoothness penalty
    assert fit.residual_px < 0.1
    # fit_turning takes the roll here, and leaves it out where there is none
    assert fit_turning(bands, tau, F, 320).roll_rad is not None
    still, _ = _increments(lambda t: 0.0 * t, shift)
    assert fit_turning(still, tau, F, 320).roll_rad is None


def test_band_halves_show_a_roll():
    """Every band keeps its points and reads the roll, also at 2.5 degrees (its dy then spans 11 px across the
    points, and a tolerance about one value dropped every band from 1.3 degrees on)."""
    img = textured((240, 320), seed=5, channels=1)
    for deg in (0.5, -0.8, 2.5):
        m = cv2.getRotationMatrix2D((159.5, 119.5), deg, 1.0)
        turned = cv2.warpAffine(img, m, (320, 240), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
        bm = measure_bands(img, turned)
        assert bm.valid.all()
        assert np.nanmedian(bm.roll) == pytest.approx(np.radians(deg), abs=0.1 * abs(np.radians(deg)))
        # the band's displacement is the centre column's: the turn about the centre moves it sideways only
        lever = bm.rows - 119.5
        want = np.column_stack([np.radians(deg) * lever, np.zeros(8)])
        assert np.abs(bm.displacements - want).max() < 0.3


def test_turning_rows_without_a_turn_are_the_row_map():
    def moved(y):
        y = np.asarray(y, float)
        return 3.0 + 0.01 * y, -2.0 + 0.005 * y

    rows = row_map(moved, 240)
    turning = TurningRows(lambda y: (*moved(y), np.zeros(np.shape(y))), (159.5, 119.5))
    a, b = rows.plane_maps((240, 320)), turning.plane_maps((240, 320))
    assert max(np.abs(a[0] - b[0]).max(), np.abs(a[1] - b[1]).max()) < 0.01


def test_a_pinholes_growth_is_part_of_the_path():
    """Bands of a turning pinhole camera (f = 230 px): off-centre rows move vertically by ``1 + y^2 / f^2`` times
    the centre's (up to 21 % more here), and the halves see a roll of ``-y / f^2`` times the pan.  With the
    focal length the turning path explains them as well as the same path's bands without growth (the
    smoothness penalty's 0.03 px); without it, it leaves six times that."""
    f = 230.0
    shift = lambda t: np.array([8 * np.sin(2 * np.pi * 4 * t), 6 * np.sin(2 * np.pi * 5 * t + 1)])  # noqa: E731
    bands, tau = _increments(lambda t: 0.0 * t, shift)
    rows, t1, t2, lever = bands[:, 0], bands[:, 1], bands[:, 2], bands[:, 6]
    base = fit_path(t1 + rows * tau, t2 + rows * tau, bands[:, 3:5], F).residual_px
    bands[:, 5] = -lever / f ** 2 * bands[:, 3]
    bands[:, 4] *= 1 + lever ** 2 / f ** 2
    roll = (lever, bands[:, 5], 40.0)
    grown = fit_path(t1 + rows * tau, t2 + rows * tau, bands[:, 3:5], F, roll=roll, growth=(lever, 1 / f ** 2))
    flat = fit_path(t1 + rows * tau, t2 + rows * tau, bands[:, 3:5], F, roll=roll)
    assert grown.residual_px < 1.1 * base < 0.04 and flat.residual_px > 5 * base


def _bent(img: np.ndarray, c: float, a: float, b: float) -> np.ndarray:
    """``img`` with the content at column ``x`` moved right by ``c + a u + b u^2`` (``u`` from the centre
    column), exactly: each output column's source found from the quadratic."""
    h, w = img.shape
    xc = (w - 1) / 2
    up = np.arange(w) - xc  # output columns
    u = (-(1 + a) + np.sqrt((1 + a) ** 2 - 4 * b * (c - up))) / (2 * b)
    map_x = np.broadcast_to((u + xc).astype(np.float32), (h, w))
    map_y = np.broadcast_to(np.arange(h, dtype=np.float32)[:, None], (h, w))
    return cv2.remap(img, np.ascontiguousarray(map_x), np.ascontiguousarray(map_y), cv2.INTER_CUBIC,
                     borderMode=cv2.BORDER_REFLECT)


def test_band_columns_say_where_the_points_they_average_lie():
    """A turn through a wide lens moves a band's content by a parabola in x (``-f theta_y (1 + x^2 / f^2)``, a tilt
    ``x y theta_x / f``): a band's :class:`BandColumns` is that motion at the mean column and squared column of
    the points it kept, whichever those are (the gyro sync's model of a band, exact for any of them): within
    0.025 px here, where the parabola's ends lie 2.5-4 px from its middle.  (The median across the band,
    ``displacements``, held about half the growth the points' mean says, with no place to model it at.)"""
    img = textured((240, 320), seed=7, channels=1)
    for c, a, b in ((3.0, 0.0, 2.5 / 140 ** 2), (-2.0, 0.01, -4.0 / 140 ** 2), (4.0, -0.015, 3.0 / 140 ** 2)):
        bm = measure_bands(img, _bent(img, c, a, b), columns=True)
        cols = bm.columns
        assert np.isfinite(cols.dx_px).sum() >= 7
        want = c + a * cols.x_px + b * cols.x2_px2
        assert np.nanmax(np.abs(cols.dx_px - want)) < 0.05, (cols.dx_px - want)
        assert np.nanmin(cols.x2_px2) > 2000  # points across the band, not only its middle
    assert measure_bands(img, img).columns is None  # only where asked
