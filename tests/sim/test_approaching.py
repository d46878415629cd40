"""The approaching camera's simulator (rsfix.sim.approaching) against the positions perspective gives."""

import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.sim.approaching import ApproachingPlane
from rsfix.sim.simulate import render_frame

W, H = 160, 120


def _dot(x, y, size=(400, 300)):
    """A source with one Gaussian dot at (x, y)."""
    gx, gy = np.meshgrid(np.arange(size[0]), np.arange(size[1]))
    return (np.exp(-((gx - x) ** 2 + (gy - y) ** 2) / 8.0) * 250).astype(np.float32)


def _centroid(img):
    gy, gx = np.mgrid[:img.shape[0], :img.shape[1]]
    w = np.clip(img - 20, 0, None)
    return np.array([(gx * w).sum() / w.sum(), (gy * w).sum() / w.sum()])


@pytest.mark.parametrize("depth", [1.0, 0.5])
def test_a_point_moves_as_perspective_says(depth):
    """A camera moving forward and sideways: a point at p0 (t = 0) is at e + (p0 - e) / (1 - a t / Z) at time t,
    e the focus of expansion c + L / a, L the sideways motion at depth 1 and a the approach."""
    lateral, approach, offset = (30.0, -15.0), 0.5, (120.0, 90.0)
    plane = ApproachingPlane(depth, lateral, approach)
    c = np.array([(W - 1) / 2, (H - 1) / 2])
    p0 = np.array([50.0, 40.0])  # where the t = 0 view shows the dot
    source = _dot(p0[0] + offset[0], p0[1] + offset[1])
    e = c + np.asarray(lateral) / approach
    for t in (0.0, 0.1, 0.3):
        seen = _centroid(render_frame(source, plane, frame_time_s=t, row_time_s=0.0, size=(W, H), offset=offset))
        want = e + (p0 - e) / (1 - approach * t / depth)
        assert np.hypot(*(seen - want)) < 0.05, (t, seen, want)


def test_rows_are_read_at_their_own_instant():
    """A rolling-shutter frame's row r shows the scene at t0 + r tau: here the rows of the global-shutter frame at
    each row's instant."""
    rng = np.random.default_rng(1)
    source = rng.random((300, 400)).astype(np.float32)
    plane, tau = ApproachingPlane(0.8, (90.0, 20.0), 1.5), 1e-3
    rs = render_frame(source, plane, frame_time_s=0.02, row_time_s=tau, size=(W, H), offset=(100, 80))
    for r in (0, 50, 119):
        gs = render_frame(source, plane, frame_time_s=0.02 + r * tau, row_time_s=0.0, size=(W, H), offset=(100, 80))
        np.testing.assert_allclose(rs[r], gs[r], atol=1e-5)


def test_the_camera_cannot_reach_the_plane():
    with pytest.raises(InputError, match="reaches the plane"):
        ApproachingPlane(0.5, (0.0, 0.0), 1.0).scale(0.6)
    with pytest.raises(InputError, match="positive"):
        ApproachingPlane(0.0)
