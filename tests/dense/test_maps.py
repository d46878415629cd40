"""The per-pixel model (rsfix.dense.maps): source maps of the frame and of its neighbours."""

import numpy as np

from helpers import dense as settings

from rsfix import SensorTiming, render_global_shutter, simulate_rolling_shutter
from rsfix.dense import correct_dense, dense_source_map
from rsfix.rs.model import RollingShutterModel
from rsfix.evaluate.metrics import psnr

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
A = 119.5


def test_constant_field_is_the_affine_model():
    v = np.array([-420.0, 260.0])
    field = np.broadcast_to(v.astype(np.float32), (240, 320, 2)).copy()
    mx, my = dense_source_map(field, T.row_time_s, A, iterations=12)
    aff = RollingShutterModel(v[0], v[1], T.row_time_s, A).affine()
    gx, gy = np.meshgrid(np.arange(320.0), np.arange(240.0))
    ex = aff[0, 0] * gx + aff[0, 1] * gy + aff[0, 2]
    ey = aff[1, 0] * gx + aff[1, 1] * gy + aff[1, 2]
    assert np.abs(mx - ex).max() < 1e-3 and np.abs(my - ey).max() < 1e-3


def test_content_that_left_the_frame_comes_from_the_neighbour(photo):
    """Fast leftward motion: the bottom-left of the anchor-instant view was out of rs_1's frame, but rs_0 saw it."""
    from rsfix.dense import dense_source_map, neighbour_maps, velocity_field
    from rsfix.image.sampling import outside
    from rsfix.image.sampling import remap_image

    v = (-900.0, 0.0)  # 30 px/frame to the left
    rs0, rs1 = simulate_rolling_shutter(photo, v, T, frames=2)
    truth = render_global_shutter(photo, v, 1 / F + A * T.row_time_s, (320, 240))
    field = velocity_field(rs1, [(rs0, -1 / F)], T.row_time_s, quality="balanced").velocity
    mx, my = dense_source_map(field, T.row_time_s, A)
    (nx, ny), = neighbour_maps(field, mx, my, [-1 / F], T.row_time_s)
    use = outside(mx, my) & ~outside(nx, ny)
    assert use[200:, :5].all() and not use[:100].any()  # bottom-left only, as the model says
    filled = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings())
    unfilled = remap_image(rs1, mx, my)
    assert psnr(filled, truth, mask=use) > 30.0
    assert psnr(filled, truth, mask=use) > psnr(unfilled, truth, mask=use) + 10
