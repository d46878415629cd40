import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.motion.windows import default_sizes, layout_windows


def test_paper_defaults_at_320x240():
    assert default_sizes(320, 240) == ((10, 10), (80, 80))
    lay = layout_windows(320, 240)
    assert lay.count == 16
    assert (lay.templates[:, 2:] == 10).all() and (lay.searches[:, 2:] == 80).all()


@pytest.mark.parametrize("size", [(320, 240), (640, 480), (1920, 1080), (100, 100), (333, 777)])
def test_windows_inside_frame_and_centred(size):
    w, h = size
    lay = layout_windows(w, h)
    s, t = lay.searches, lay.templates
    assert (s[:, 0] >= 0).all() and (s[:, 1] >= 0).all()
    assert (s[:, 0] + s[:, 2] <= w).all() and (s[:, 1] + s[:, 3] <= h).all()
    assert (t[:, 0] >= s[:, 0]).all() and (t[:, 0] + t[:, 2] <= s[:, 0] + s[:, 2]).all()
    assert (t[:, 1] >= s[:, 1]).all() and (t[:, 1] + t[:, 3] <= s[:, 1] + s[:, 3]).all()
    assert np.allclose(lay.centres.mean(axis=0), ((w - 1) / 2, (h - 1) / 2), atol=1.0)
    assert (lay.reach >= 0).all()


def test_scales_with_size():
    (m, n), (u, v) = default_sizes(1280, 960)
    assert (m, n, u, v) == (40, 40, 320, 320)


def test_image_smaller_than_layout():
    with pytest.raises(InputError, match="smaller than one"):
        layout_windows(60, 40, template=(10, 10), search=(80, 80))
    with pytest.raises(InputError):
        layout_windows(320, 240, template=(20, 20), search=(10, 10))
