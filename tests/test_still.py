"""rsfix.still.correct_still: what it refuses (its corrections are tested with the models they use)."""

import numpy as np
import pytest

from rsfix import InputError, Preview, TimingSpec, correct_still

T = TimingSpec(readout_ms=20, fps=30)


@pytest.mark.parametrize("image, said", [
    (np.full((60, 80), np.nan, np.float32), "NaN"),
    (np.full((60, 80), 200.0), "0..1 scale"),
    (np.zeros((60, 80), np.int32), "dtype int32"),
    (np.zeros((60, 80, 2), np.uint8), "shape (60, 80, 2)"),
    (np.zeros(5), "shape (5,)"),
    ("shot.png", "is a path"),
    (None, "dtype object"),
])
def test_the_still_is_checked_like_every_image(image, said):
    with pytest.raises(InputError, match=said.replace("(", r"\(").replace(")", r"\)")):
        correct_still(image, T, velocity=(100.0, 0.0))


def test_the_timing_is_a_spec_or_the_stills_own(texture):
    from rsfix import SensorTiming

    shot = texture[:120, :160]
    with pytest.raises(InputError, match="timing must be a TimingSpec"):
        correct_still(shot, 20.0, velocity=(100.0, 0.0))
    with pytest.raises(InputError, match="the timing is for a 80x60 frame"):
        correct_still(shot, SensorTiming.from_readout_ms(60, 80, 20.0), velocity=(100.0, 0.0))
    own = correct_still(shot, SensorTiming.from_readout_ms(120, 160, 20.0, fps=30), velocity=(100.0, 0.0))
    assert np.array_equal(own.image, correct_still(shot, T, velocity=(100.0, 0.0)).image)


def test_preview_frames_are_checked(texture):
    shot = texture[:120, :160]
    with pytest.raises(InputError, match="preview.prev holds NaN"):
        correct_still(shot, T, preview=Preview(np.full((60, 80), np.nan, np.float32), shot[::2, ::2]))
    with pytest.raises(InputError, match=r"preview frames differ \(80x60 gray and 80x60 with 3 channels\)"):
        correct_still(shot, T, preview=Preview(shot[::2, ::2, 0], shot[::2, ::2]))
    with pytest.raises(InputError, match="is_input says the still is preview.curr, but they differ"):
        correct_still(shot, T, preview=Preview(shot[::2, ::2], shot[::2, ::2], is_input=True))


def test_zoom_auto_hides_the_borders_of_a_rolling_still(tmp_path):
    """The rotation field corrects a rolling still: zoom auto is sized from its map (the translation's affine alone
    left one-pixel strips undefined: 721 pixels at 640x480)."""
    from rsfix._cli.main import main
    from rsfix.image.io import read_image, write_image
    from rsfix.sim.demo import sample_image

    photo = str(tmp_path / "photo.png")
    write_image(photo, sample_image())
    assert main(["simulate", photo, "-o", str(tmp_path / "r_%02d.png"), "--rotation", "0,10,30", "--fov", "70",
                 "--size", "640x480", "--fps", "30", "--readout-ms", "30", "--frames", "2"]) == 0
    out = {}
    for border in ("constant", "replicate"):
        assert main(["correct", str(tmp_path / "r_01.png"), "--preview", str(tmp_path / "r_00.png"),
                     str(tmp_path / "r_01.png"), "--fps", "30", "--readout-ms", "30", "--zoom", "auto", "--border",
                     border, "-o", str(tmp_path / f"{border}.png"), "--json"]) == 0
        out[border] = read_image(tmp_path / f"{border}.png").astype(int)
    assert (np.abs(out["constant"] - out["replicate"]).max(axis=2) > 0).sum() == 0  # no pixel from outside
