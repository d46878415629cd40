"""Flow stage (rsfix.dense.flow) against known warps."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from rsfix.dense.flow import FlowSettings, dense_flow, fit_homography, forward_backward_error, plausible_homography
from rsfix.image.luma import luma_u8

H, W = 480, 640


def _rotation(deg: float, shift=(0.0, 0.0)) -> np.ndarray:
    m = cv2.getRotationMatrix2D((W / 2, H / 2), deg, 1.0)
    m[:, 2] += shift
    return np.vstack([m, [0, 0, 1]])


def _pair(photo, hom):
    """(a, b, true flow at a's pixels): b shows a's content moved by the homography ``hom``."""
    a = photo[:H, :W]
    b = cv2.warpPerspective(a, hom, (W, H), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    gx, gy = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    p = cv2.perspectiveTransform(np.stack([gx, gy], -1).reshape(-1, 1, 2), hom).reshape(H, W, 2)
    return a, b, (p - np.stack([gx, gy], -1)).astype(np.float32)


def _interior_error(f, truth, margin=48):
    e = np.hypot(*(f - truth)[margin:-margin, margin:-margin].transpose(2, 0, 1))
    return float(np.median(e))


def test_fit_homography_recovers_a_known_warp(photo):
    hom = _rotation(3.0, (12.0, -7.0))
    hom[2, :2] = (1e-5, -2e-5)  # a little perspective
    a, b, _ = _pair(photo, hom)
    est = fit_homography(luma_u8(a), luma_u8(b))
    corners = np.array([[[0, 0]], [[W - 1, 0]], [[0, H - 1]], [[W - 1, H - 1]]], np.float64)
    err = np.hypot(*(cv2.perspectiveTransform(corners, est) - cv2.perspectiveTransform(corners, hom)).reshape(-1, 2).T)
    assert err.max() < 0.5, err


def test_fit_homography_gives_none_without_texture():
    flat = np.full((H, W), 128, np.uint8)
    assert fit_homography(flat, flat) is None


def test_prealignment_rescues_a_large_rotation(photo):
    """8 degrees about the centre moves the corners by about 55 px (measured median error: DIS 0.28 px, fused 0.04)."""
    a, b, truth = _pair(photo, _rotation(8.0))
    plain = _interior_error(dense_flow(a, b, FlowSettings()), truth)
    fused = _interior_error(dense_flow(a, b, FlowSettings(prealign=True)), truth)
    assert fused < 0.1 and fused < plain / 3, (plain, fused)


def test_coarse_start_rescues_a_large_translation(photo):
    """120 px across a 640-wide frame: DIS fast alone loses it (measured median error 130 px), started from the
    coarse stage's translation it holds (below 0.001 px)."""
    shift = np.array([[1.0, 0, 120.0], [0, 1.0, 12.0], [0, 0, 1.0]])
    a, b, truth = _pair(photo, shift)
    fast = FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_FAST)
    plain = _interior_error(dense_flow(a, b, replace(fast, coarse_start_px=None)), truth)
    started = _interior_error(dense_flow(a, b, fast), truth)
    assert started < 0.1 and plain > 10 * started, (plain, started)


@pytest.mark.parametrize("shift", [3, 40])
def test_prealignment_falls_back_to_plain_dis_without_corners(shift):
    """Without corners to fit a homography to, the pre-aligned flow is plain DIS's, its coarse start included (a
    fresh clip's first pair, 30 px a frame, was measured from zero there: 5 px for 30, and the warm starts kept it)."""
    a = np.full((H, W), 90, np.uint8)
    a[:, W // 2:] = 160  # one straight edge: no corners to fit a homography to
    b = np.roll(a, shift, axis=1)
    assert fit_homography(a, b) is None
    assert np.array_equal(dense_flow(a, b, FlowSettings(prealign=True)), dense_flow(a, b, FlowSettings()))


def test_a_wrong_warm_start_is_checked_against_the_coarse_translation(photo, monkeypatch):
    """A warm start from a wrong flow (the pair before's, itself wrong) can keep it pair after pair (a fresh clip's
    content held DIS at its start: its dense shot stayed at 18-21 dB where 52 were due).  Here DIS is made to keep
    any start 20 px or more off; a flow whose median is grossly far from the coarse translation is measured again
    from that translation, and the one that matches better is kept."""
    from rsfix.dense import flow as flow_module
    from rsfix.dense.flow import dense_flow_both

    real = flow_module._dis

    def stuck(a, b, s, init=None):
        got = real(a, b, s, init)
        return init if init is not None and np.hypot(*np.median((got - init).reshape(-1, 2), axis=0)) > 20 else got

    monkeypatch.setattr(flow_module, "_dis", stuck)
    a, b, truth = _pair(photo, np.array([[1.0, 0, -19.4], [0, 1.0, -23.3], [0, 0, 1.0]]))
    wrong = np.zeros((H, W, 2), np.float32)
    wrong[...] = (5.0, 5.0)
    f, g = dense_flow_both(a, b, FlowSettings(), init=(wrong, -wrong))
    assert _interior_error(f, truth) < 0.1
    assert np.allclose(np.median(g[60:-60, 60:-60].reshape(-1, 2), axis=0), (19.4, 23.3), atol=0.1)


def test_forward_backward_error_is_zero_for_a_consistent_pair():
    f = np.broadcast_to(np.float32([4.0, -2.5]), (60, 80, 2)).copy()
    err = forward_backward_error(f, -f)
    assert np.abs(err).max() < 1e-5
    assert np.allclose(forward_backward_error(f, np.zeros_like(f)), np.hypot(4.0, 2.5))


def test_implausible_homographies_are_refused():
    assert plausible_homography(_rotation(8.0, (20.0, -10.0)), (H, W))
    assert not plausible_homography(_rotation(0.0, (500.0, 0.0)), (H, W))  # a corner moved most of the frame
    flip = np.eye(3)
    flip[2] = (0.0, 0.01, -1.0)  # the horizon crosses the frame: part of it maps behind the camera
    assert not plausible_homography(flip, (H, W))
    assert not plausible_homography(np.full((3, 3), np.nan), (H, W))


def test_both_directions_share_one_homography(photo):
    """The reverse flow pre-aligned with the inverse of the forward homography is as accurate as its own fit."""
    from rsfix.dense.flow import dense_flow_both

    hom = _rotation(6.0, (9.0, 4.0))
    a, b, truth = _pair(photo, hom)
    _, _, truth_back = _pair(photo, np.linalg.inv(hom))  # b -> a is the inverse warp, at b's pixels
    s = FlowSettings(prealign=True)
    f_ab, f_ba = dense_flow_both(a, b, s)
    assert _interior_error(f_ab, truth) < 0.1
    assert _interior_error(f_ba, truth_back) < 0.1
    m = slice(48, -48)
    assert np.median(forward_backward_error(f_ab, f_ba)[m, m]) < 0.1


def test_both_directions_in_parallel_are_the_sequential_flows(photo):
    """The backward flow measured in its own thread is the same flow, bit for bit."""
    from rsfix.dense.flow import dense_flow_both

    a, b, _ = _pair(photo, _rotation(3.0, (5.0, -2.0)))
    for s in (FlowSettings(prealign=True), FlowSettings()):
        together = dense_flow_both(a, b, s)
        one_by_one = dense_flow_both(a, b, s, parallel=False)
        for x, y in zip(together, one_by_one):
            np.testing.assert_array_equal(x, y)


def test_a_kept_dis_object_measures_what_a_new_one_does(photo):
    """The thread's DIS object kept between calls (rsfix.dense.flow._dis_for) gives every flow of a sequence of
    pairs, cold and warm-started, and cold after warm, bit for bit as a new object does, and no flow it returned
    changes later."""
    from rsfix.dense import flow as fl

    s = FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM, finest_scale=0)
    lumas = [luma_u8(photo[k * 7:k * 7 + 270, k * 11:k * 11 + 480]) for k in range(4)]

    def new(a, b, init):
        dis = cv2.DISOpticalFlow_create(s.preset)
        dis.setFinestScale(s.finest_scale)
        return dis.calc(a, b, None if init is None else init.copy())

    kept, fresh, before = [], [], None
    for a, b in zip(lumas, lumas[1:]):
        for x, y in ((a, b), (b, a)):
            kept.append(fl._dis(x, y, s, before))
            fresh.append(new(x, y, before))
        before = fresh[-2]
    for x, y in ((lumas[0], lumas[1]), (lumas[2], lumas[1])):  # cold again after warm starts (OpenCV's DIS keeps
        kept.append(fl._dis(x, y, s))  # taking its output buffer for a first guess once it was given one)
        fresh.append(new(x, y, None))
    copies = [f.copy() for f in kept]
    assert fl._dis_for(s, (270, 480)) is fl._dis_for(s, (270, 480))
    for k, f, c in zip(kept, fresh, copies):
        np.testing.assert_array_equal(k, f)
        np.testing.assert_array_equal(k, c)
    big = (fl.DIS_REUSE_MAX_PX + 1, 1)
    assert fl._dis_for(s, big) is not fl._dis_for(s, big)
    assert fl._dis_for(s, (270, 480)) is not fl._dis_for(s, (272, 480))  # one object a size: another may crash it
    small = [fl._dis(luma[:h, :h], luma[:h, :h], s) for h in (40, 48, 56, 64, 72, 40) for luma in lumas[:1]]
    assert len(fl._DIS_OBJECTS.by_setting) <= fl.DIS_KEPT and all(f.shape[2] == 2 for f in small)


def test_a_homography_far_from_the_coarse_translation_is_checked(photo, monkeypatch):
    """Corners can fit a plausible but wrong homography (a fresh case: 10 px up for 20 px down a frame), and the
    warm starts then keep its flow for the whole shot: one whose move of the centre is far from the coarse stage's
    translation is fused with DIS started from that translation."""
    import rsfix.dense.flow as flow

    a = np.ascontiguousarray(luma_u8(photo)[100:340, 100:420])  # 320 x 240, the harness's and a working grid's size
    b = np.ascontiguousarray(luma_u8(photo)[119:359, 119:439])  # the content moved by (-19, -19)
    truth = np.full(a.shape + (2,), -19.0, np.float32)
    wrong = np.array([[1.068, 0.021, -17.3], [0.015, 1.087, -1.6], [0, 0, 1.0]])
    assert plausible_homography(wrong, a.shape)
    monkeypatch.setattr(flow, "fit_homography", lambda *args, **kw: wrong)
    fs = FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM, prealign=True, fuse=False)
    checked = _interior_error(dense_flow(a, b, fs), truth, 24)
    monkeypatch.setattr(flow, "HOMOGRAPHY_COARSE_PX", np.inf)  # the check off: DIS after the wrong homography
    unchecked = _interior_error(dense_flow(a, b, fs), truth, 24)
    assert checked < 0.1 and unchecked > 2 * checked, (checked, unchecked)  # measured 0.02 / 0.21 px
