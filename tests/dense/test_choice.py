"""--model auto (rsfix.dense.choice): one velocity where one fits the frame's flow, per pixel where an object
moving its own way (or depth) breaks it; the default global model tears such a frame, auto does not."""

import numpy as np
import pytest

from helpers import interior, textured

from rsfix import MotionPath, SensorTiming, render_frame
from rsfix.dense.choice import fit_one_motion, uniform_field
from rsfix.dense.velocity import VelocityField
from rsfix.evaluate.metrics import psnr
from rsfix.evaluate.quality import sharpness_kept, torn_share
from rsfix.options import CorrectionSettings, WarpOptions
from rsfix.still import Preview, correct_still
from rsfix.timing import TimingSpec

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
PAN = (300.0, 40.0)


def _frames(scene, path, obj=None, opath=None):
    """The pair (rs_0, rs_1) and the truth of rs_1 at its middle row; with ``obj`` (an image and its mask on a
    canvas of the scene's size) in front, moving along ``opath``."""
    tau, a, size = T.row_time_s, (T.rows - 1) / 2, (320, 240)
    shots = [(0.0, tau), (1 / F, tau), (1 / F + a * tau, 0.0)]
    out = [render_frame(scene, path, frame_time_s=t, row_time_s=r, size=size).astype(np.float32) for t, r in shots]
    if obj is not None:
        img, mask = obj
        for k, (t, r) in enumerate(shots):
            o = render_frame(img, opath, frame_time_s=t, row_time_s=r, size=size).astype(np.float32)
            m = render_frame(mask, opath, frame_time_s=t, row_time_s=r, size=size, interp="linear")[..., None]
            out[k] = out[k] * (1 - m) + o * m
    return [np.clip(x + 0.5, 0, 255).astype(np.uint8) for x in out]


@pytest.fixture(scope="module")
def scene():
    return textured((480, 640), seed=3)


def _object(scene):
    img, mask = np.zeros_like(scene), np.zeros(scene.shape[:2], np.float32)
    img[190:290, 250:390] = textured((100, 140), seed=9, sigma=1.0)
    mask[190:290, 250:390] = 1.0
    return img, mask


def _corrected(model, frames):
    """The kernel is pinned to ``cubic-clamped``: these tests judge the model's choice, and the default
    ``cubic-phase`` gives back detail the simulator's own cubic rendering of the truth does not have (on this
    noise texture the pan's truth: global 49.16 -> 48.20 dB, dense 49.36 -> 48.68; the kernel's own test against
    an area-averaged truth: ``tests/image/test_phase.py``)."""
    rs0, rs1, gs1 = frames
    settings = CorrectionSettings(model=model, warp=WarpOptions(interp="cubic-clamped"))
    r = correct_still(rs1, TimingSpec(readout_fraction=1.0, fps=F), settings,
                      preview=Preview(rs0, rs1, is_input=True))
    return r, psnr(r.image, gs1, mask=interior()), torn_share(r.image, gs1, rs1)


def test_auto_corrects_a_pure_pan_with_one_velocity(scene):
    """A camera's pan alone: auto finds one motion (no pixel departs) and corrects as the global model does
    (measured 49.03 dB, the global model 49.16, the dense model 49.36), without the dense model's blend of views
    (sharpness kept 1.066 against 1.052; the global model 1.064)."""
    frames = _frames(scene, MotionPath.constant(PAN))
    auto, p_auto, _ = _corrected("auto", frames)
    dense, p_dense, _ = _corrected("dense", frames)
    _, p_glob, _ = _corrected("global", frames)
    assert auto.flow.model == "global" and auto.flow.departing_share < 0.005
    assert dense.flow.model == "dense"
    assert abs(p_auto - p_glob) < 0.5 and p_auto > p_dense - 0.5, (p_auto, p_glob, p_dense)
    assert sharpness_kept(auto.image, frames[2]) > sharpness_kept(dense.image, frames[2]) + 0.005
    assert auto.to_json()["model"] == "global" and auto.to_json()["model_asked"] == "auto"
    # one velocity: constant, as the global model corrects; per pixel on a pair, rigid (the default auto)
    assert auto.to_json()["trajectory_used"] == "constant" and dense.to_json()["trajectory_used"] == "rigid"


def test_auto_takes_the_dense_model_where_an_object_moves_its_own_way(scene):
    """An object moving against the pan: one velocity tears it (the default global model makes blocks worse than
    leaving them), auto judges that one motion does not fit (17 % of the pixels depart) and corrects per pixel: torn
    share measured 6.8 % -> 0.0 %, PSNR 25.1 -> 33.5 dB."""
    own = np.array([-250.0, 150.0])
    obj = _object(scene)
    frames = _frames(scene, MotionPath.constant(PAN), obj, MotionPath.constant(np.add(PAN, own)))
    auto, p_auto, torn_auto = _corrected("auto", frames)
    glob, p_glob, torn_glob = _corrected("global", frames)
    assert auto.flow.model == "dense" and auto.flow.departing_share > 0.05
    assert torn_glob > 0.03 and torn_auto <= 0.01, (torn_glob, torn_auto)
    assert p_auto > p_glob + 3.0, (p_auto, p_glob)
    doc = auto.to_json()
    assert doc["model_used"] == "dense" and 0.0 <= doc["flow_unreliable"] <= 1.0 and doc["sharpness_kept"] > 0.5


def test_fit_one_motion_counts_the_pixels_one_velocity_would_move_elsewhere():
    """A uniform field fits; a quarter of the frame moving 60 px/s faster departs by 60 x tau x |y - a| px, more
    than half a pixel on the rows far enough from the anchor."""
    h, w, tau = 100, 80, 1e-3
    v = np.full((h, w, 2), (100.0, 0.0), np.float32)
    every = np.ones((h, w), bool)
    field = VelocityField(v, every, (every,), (v,))
    assert fit_one_motion(field, tau, 49.5).one
    v2 = v.copy()
    v2[:, :20, 0] += 60.0  # departs where 60 * 1e-3 * |y - 49.5| > 0.5: |y - 49.5| > 8.3, 84 of 100 rows
    fit = fit_one_motion(VelocityField(v2, every, (every,), (v2,)), tau, 49.5)
    assert not fit.one and fit.departing_share == pytest.approx(0.25 * 84 / 100)
    assert fit.velocity_px_s == (100.0, 0.0)
    flat = uniform_field(VelocityField(v2, every, (every,), (v2,)))
    assert np.all(flat.velocity == flat.velocity[0, 0]) and flat.reliable.all()


def test_auto_in_video_says_per_frame_what_corrected_it(scene):
    """A clip of a pan: every frame with both neighbours is corrected with one velocity and says so (the motion
    log's ``model``: the global model's ``accelerating``, the ends of the clip ``constant``), with the share of its
    flow judged unreliable."""
    from rsfix.options import CorrectedBy
    from rsfix.video.corrector import Corrector

    frames = [render_frame(scene, MotionPath.constant(PAN), frame_time_s=k / F, row_time_s=T.row_time_s,
                           size=(320, 240)) for k in range(4)]
    c = Corrector(TimingSpec(readout_fraction=1.0, fps=F), CorrectionSettings(model="auto"))
    out = [o for k, f in enumerate(frames) for o in c.push(f, k / F)] + c.finish()
    by = [o.motion.corrected_by for o in out]
    assert by == [CorrectedBy.CONSTANT, CorrectedBy.ACCELERATING, CorrectedBy.ACCELERATING, CorrectedBy.CONSTANT]
    assert all(o.motion.flow_unreliable is not None and o.motion.to_json()["flow_unreliable"] <= 0.01 for o in out)
