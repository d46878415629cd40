"""The global model (rsfix.rs.model): the affine map and the accelerating per-row map."""

import numpy as np
import pytest

from rsfix import RollingShutterModel, SensorTiming, plan_correction
from rsfix.image.sampling import pixel_grid

F = 30.0
H, W = 240, 320
T = SensorTiming.from_readout_fraction(H, W, 1.0, F)
TAU = T.row_time_s
A = (H - 1) / 2


def test_affine_matches_point_motion():
    """The affine model is the exact solution of y' = y + v_y tau (y' - a), x' = x + v_x tau (y' - a)."""
    m = RollingShutterModel(-450.0, 260.0, T.row_time_s, 77.0)
    pts = np.array([[0.0, 0.0], [100.0, 200.0], [319.0, 239.0]])
    out = m.distort_points(pts)
    tau = T.row_time_s
    assert np.allclose(out[:, 1], pts[:, 1] + 260.0 * tau * (out[:, 1] - 77.0))
    assert np.allclose(out[:, 0], pts[:, 0] - 450.0 * tau * (out[:, 1] - 77.0))


def test_paper_matrix_first_order():
    m = RollingShutterModel(30.0, 20.0, T.row_time_s, 0.0)  # small motion: v tau << 1
    assert np.allclose(m.paper_affine(240), m.affine(), atol=2e-4)
    big = RollingShutterModel(600.0, 600.0, T.row_time_s, 0.0)
    assert not np.allclose(big.paper_affine(240), big.affine(), atol=1e-3)
    with pytest.raises(ValueError, match="top"):
        plan_correction((1, 1), T, anchor="middle", affine="paper")


def test_global_map_without_acceleration_is_the_affine_model():
    from rsfix.rs.model import accelerating_source_map

    for v, a in (((240.0, -90.0), A), ((-500.0, 300.0), 0.0)):
        mx, my = accelerating_source_map(v, (0.0, 0.0), T, a, velocity_row=A)
        m = RollingShutterModel(*v, TAU, a).affine()
        gx, gy = pixel_grid(H, W)
        np.testing.assert_allclose(mx, m[0, 0] * gx + m[0, 1] * gy + m[0, 2], atol=1e-3)
        np.testing.assert_allclose(my, m[1, 0] * gx + m[1, 1] * gy + m[1, 2], atol=1e-3)
