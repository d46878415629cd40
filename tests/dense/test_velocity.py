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


def test_a_flow_that_matches_far_worse_than_the_other_side_is_not_used():
    """Two neighbours: where one flow's matching error is far above the other's (an occlusion, a thin object
    that one flow lost), the velocity is the other flow's alone; elsewhere the two are averaged."""
    from dataclasses import replace

    from rsfix.dense import QUALITY
    from rsfix.dense.velocity import NeighbourFlow, velocity_from_flows

    h, w = 40, 60
    d = np.float32(1 / F) * np.float32(300.0)  # 10 px a frame, no vertical motion
    back = np.zeros((h, w, 2), np.float32)
    back[..., 0] = -d
    fwd = np.zeros((h, w, 2), np.float32)
    fwd[..., 0] = d
    fwd[10:20, 20:30, 0] = d / 2  # the flow to the next frame fails here ...
    e_back = np.full((h, w), 3.0, np.float32)
    e_fwd = np.full((h, w), 3.0, np.float32)
    e_fwd[10:20, 20:30] = 40.0    # ... and its matching error says so
    flows = [NeighbourFlow(back, None, -1 / F, error=e_back), NeighbourFlow(fwd, None, 1 / F, error=e_fwd)]
    q = QUALITY["balanced"]
    vf = velocity_from_flows(flows, T.row_time_s, quality=q)
    assert np.allclose(vf.velocity[10:20, 20:30, 0], 300.0, rtol=1e-4)   # the earlier flow alone
    assert not vf.usable[1][10:20, 20:30].any() and vf.usable[1][:10].all() and vf.usable[0].all()
    assert np.allclose(vf.velocity[:10, ..., 0], 300.0, rtol=1e-4)
    off = velocity_from_flows(flows, T.row_time_s, quality=replace(q, mismatch_ratio=None))
    assert np.allclose(off.velocity[10:20, 20:30, 0], 225.0, rtol=1e-3)  # both averaged: 300 and 150
    same = [replace(n, error=e_back) for n in flows]  # errors alike everywhere: the plain mean
    assert np.array_equal(velocity_from_flows(same, T.row_time_s, quality=q).velocity, off.velocity)
    r = flows[1].reversed(-1 / F)
    assert r.error is None and r.back_error is e_fwd
