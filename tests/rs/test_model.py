"""The global model (rsfix.rs.model): the affine map and the accelerating per-row map."""

import numpy as np
import pytest

from rsfix import RollingShutterModel, SensorTiming
from rsfix.rs.correct import frame_correction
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
        frame_correction((1, 1), T, anchor="middle", affine="paper")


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

    from rsfix.stabilize.framing import Framing, zoom_maps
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


@pytest.mark.parametrize("bend", [0.0, 6.0, 40.0])
def test_row_map_strips_follow_its_maps(bend):
    """RowMap.plane_strips: each band's affine within 0.01 px of plane_maps at every pixel, luma and chroma,
    under a zoom and shift; a motion that bends within the frame gets more, narrower bands (``bend``: px of a
    sine over the frame, 40 is far more than a frame of real shake); a turn has none."""
    from rsfix.stabilize.framing import Framing
    from rsfix.rs.model import row_map

    rows, cols = 240, 320

    def moved(y):
        t = (np.asarray(y) - 119.5) / rows
        return 30 * t + bend * np.sin(9 * t), 12 * t + 0.5 * bend * np.cos(7 * t)

    rm = row_map(moved, rows)
    framing = Framing(1.08, cols, rows, np.array([[2.5, -1.25]])).matrix(0)
    counts = []
    for shape, sub in (((rows, cols), (1, 1)), ((rows // 2, cols // 2), (2, 2)), ((rows, cols // 2), (2, 1))):
        mx, my = rm.plane_maps(shape, sub, framing)
        strips = rm.plane_strips(shape, sub, framing)
        covered = np.concatenate([np.arange(y0, y1) for y0, y1, _ in strips])
        assert np.array_equal(covered, np.arange(shape[0]))
        for y0, y1, m in strips:
            gx, gy = np.meshgrid(np.arange(shape[1]), np.arange(y1 - y0))
            assert np.abs(m[0, 0] * gx + m[0, 1] * gy + m[0, 2] - mx[y0:y1]).max() <= 0.0101
            assert np.abs(m[1, 0] * gx + m[1, 1] * gy + m[1, 2] - my[y0:y1]).max() <= 0.0101
        counts.append(len(strips))
    assert counts[0] == 8 if bend == 0 else counts[0] > 8
    turn = np.array([[1.0, 0.01, 0.0], [-0.01, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert rm.plane_strips((rows, cols), (1, 1), turn) is None


def test_frames_warped_by_strips_match_the_remap():
    """A YUV 4:2:0 frame (10-bit, alpha; smooth content) along a RowMap: band by band as through the full maps,
    within one level (the two OpenCV routes round positions to 1/32 px differently) at under 10 % of pixels
    inside a 12 px margin (at the edge, where the black border is blended in, up to 3 levels measured)."""
    import cv2

    from rsfix.image.sampling import remap_image
    from rsfix.stabilize.framing import Framing
    from rsfix.rs.model import row_map
    from rsfix.image.frame import YuvFrame

    rows, cols = 120, 160
    rng = np.random.default_rng(4)
    def smooth(shape):
        return cv2.GaussianBlur(rng.uniform(0, 1023, shape).astype(np.float32), (0, 0), 2.0).astype(np.uint16)

    f = YuvFrame(smooth((rows, cols)), smooth((60, 80)), smooth((60, 80)), 0.0, bit_depth=10, a=smooth((rows, cols)))

    def moved(y):
        t = (np.asarray(y) - 59.5) / rows
        return 25 * t + 3 * np.sin(5 * t), 9 * t

    rm = row_map(moved, rows)
    framing = Framing(1.05, cols, rows, np.array([[1.5, 0.75]])).matrix(0)
    out = f.warp_rows(rm, framing, interp="linear", border="constant")
    black_y, black_c = f._black
    for name, sub, bv in (("y", (1, 1), black_y), ("a", (1, 1), 0.0), ("u", (2, 2), black_c), ("v", (2, 2), black_c)):
        plane = getattr(f, name)
        ref = remap_image(plane, *rm.plane_maps(plane.shape, sub, framing), interp="linear", border="constant",
                          border_value=bv)
        m = 12 // sub[0]
        d = np.abs(getattr(out, name).astype(int) - ref.astype(int))[m:-m, m:-m]
        assert d.max() <= 1 and (d > 0).mean() < 0.1, (name, d.max(), (d > 0).mean())
