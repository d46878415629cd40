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


def test_row_map_builds_each_planes_map_as_the_full_maps_would():
    """RowMap.plane_maps against the full-size route it replaces: row_source_map, then the zoom/shift grid
    (zoom_maps), then chroma by resizing the luma maps."""
    import cv2

    from rsfix.rs.framing import Framing, zoom_maps
    from rsfix.rs.model import row_map, row_source_map

    rows, cols = 90, 120

    def moved(y):
        t = (np.asarray(y) - 44.5) * 1e-4
        return 300 * t + 2.0 * np.sin(40 * t), 80 * t

    full = row_source_map(moved, rows, cols)
    rm = row_map(moved, rows)
    mx, my = rm.plane_maps((rows, cols))
    assert np.abs(mx - full[0]).max() < 1e-4 and np.abs(my - full[1]).max() < 1e-4
    framing = Framing(1.08, cols, rows, np.array([[2.5, -1.25]]))
    (zx, zy), = zoom_maps([full], framing.grid(0))
    mx, my = rm.plane_maps((rows, cols), (1, 1), framing.matrix(0))
    inner = (slice(8, -8), slice(8, -8))
    assert np.abs(mx - zx)[inner].max() < 1e-3 and np.abs(my - zy)[inner].max() < 1e-3
    cx, cy = rm.plane_maps((rows // 2, cols // 2), (2, 2), framing.matrix(0))
    rx = (cv2.resize(zx, (cols // 2, rows // 2), interpolation=cv2.INTER_LINEAR) - 0.5) / 2
    ry = (cv2.resize(zy, (cols // 2, rows // 2), interpolation=cv2.INTER_LINEAR) - 0.5) / 2
    inner = (slice(4, -4), slice(4, -4))
    assert np.abs(cx - rx)[inner].max() < 2e-3 and np.abs(cy - ry)[inner].max() < 2e-3
