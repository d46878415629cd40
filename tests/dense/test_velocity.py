"""The per-pixel scaler (rsfix.dense.velocity): flow to velocity and back."""

import numpy as np

from rsfix import SensorTiming
from rsfix.dense.velocity import resample_velocity, velocity_from_flow

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)


def test_velocity_from_flow_inverts_the_timing():
    # content moving at v: between frames dt apart, a point at row r1 moved v (dt + (r1 - r0) tau)
    v = np.array([300.0, 120.0])
    d = v / F / (1 - v[1] * T.row_time_s)  # exact displacement to the next frame
    flow = np.broadcast_to(d.astype(np.float32), (4, 4, 2))
    assert np.allclose(velocity_from_flow(flow, 1 / F, T.row_time_s, later=True)[0, 0], v, rtol=1e-5)
    assert np.allclose(velocity_from_flow(-flow, 1 / F, T.row_time_s, later=False)[0, 0], v, rtol=1e-5)


def test_resample_velocity_scales_to_the_capture_grid():
    v = np.zeros((120, 160, 2), np.float32)
    v[..., 0], v[..., 1] = 10.0, -4.0
    r = resample_velocity(v, (320, 240))
    assert r.shape == (240, 320, 2) and np.allclose(r[..., 0], 20.0) and np.allclose(r[..., 1], -8.0)
