"""OpenCV's thread count while the dense model corrects a video (rsfix._cv)."""

import cv2
import pytest

from helpers import FPS, READOUT_MS, make_clip

from rsfix import CorrectionSettings, EncodeOptions, MotionPath, SensorTiming, TimingSpec
from rsfix._cv import one_cv_thread
from rsfix.sim.simulate import render_clip
from rsfix.video import pipeline


def test_one_cv_thread_restores_the_callers_count():
    before = cv2.getNumThreads()
    with one_cv_thread():
        assert cv2.getNumThreads() == 1
    assert cv2.getNumThreads() == before
    with pytest.raises(RuntimeError), one_cv_thread():
        raise RuntimeError("inside")
    assert cv2.getNumThreads() == before


@pytest.mark.parametrize("model", ["dense", "global"])
def test_the_dense_model_corrects_on_one_cv_thread(tmp_path, texture, monkeypatch, model):
    """The dense model's frames are corrected with one OpenCV thread, the global model's with the caller's count;
    the caller's count is back afterwards."""
    t = SensorTiming.from_readout_ms(120, 160, READOUT_MS, fps=FPS)
    src, out = tmp_path / "in.mp4", tmp_path / "out.mp4"
    make_clip(src, [p[0] for p in render_clip(texture, MotionPath.constant((150.0, 40.0)), t, 4)])
    seen = []
    correct = pipeline._correct_frames

    def spy(*args, **kw):
        seen.append(cv2.getNumThreads())
        return correct(*args, **kw)

    monkeypatch.setattr(pipeline, "_correct_frames", spy)
    before = cv2.getNumThreads()
    pipeline.correct_video(src, out, TimingSpec(readout_ms=READOUT_MS), CorrectionSettings(model),
                           encode=EncodeOptions(crf=0, preset="ultrafast"))
    assert seen == [1 if model == "dense" else before]
    assert cv2.getNumThreads() == before
