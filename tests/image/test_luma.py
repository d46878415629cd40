import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.image.luma import BT601, to_luma


def test_bt601_weights_all_dtypes():
    rgb = np.array([[[10, 200, 30], [255, 0, 0]]], dtype=np.uint8)
    expect = rgb.astype(np.float64) @ np.array(BT601)
    assert np.allclose(to_luma(rgb), expect, atol=1e-3)
    assert np.allclose(to_luma(rgb.astype(np.uint16) * 257), expect * 257, rtol=1e-5)
    assert np.allclose(to_luma(rgb / 255.0), expect / 255.0, atol=1e-6)


def test_gray_and_rgba():
    gray = np.arange(12, dtype=np.uint8).reshape(3, 4)
    assert np.array_equal(to_luma(gray), gray.astype(np.float32))
    assert np.array_equal(to_luma(gray[:, :, None]), gray.astype(np.float32))
    rgba = np.dstack([np.full((3, 4, 3), 100, np.uint8), np.zeros((3, 4), np.uint8)])
    assert np.allclose(to_luma(rgba), 100.0, atol=1e-3)  # alpha ignored


@pytest.mark.parametrize("bad", [np.zeros((3, 4, 2)), np.zeros((3, 4, 5)), np.zeros((2, 3, 4, 3)),
                                 np.zeros((3, 4), bool)])
def test_bad_shapes(bad):
    with pytest.raises(InputError):
        to_luma(bad)
