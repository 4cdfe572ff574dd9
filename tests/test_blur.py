import numpy as np
import pytest

from eventdc.errors import EventDCError
from eventdc.synth.blur import radial_blur


def test_zero_strength_and_single_step_are_identity(rng):
    img = rng.random((20, 30, 3)).astype(np.float32)
    np.testing.assert_array_equal(radial_blur(img, 0.0, 8), img)
    np.testing.assert_array_equal(radial_blur(img, 0.3, 1), img)


def test_constant_image_keeps_its_value():
    img = np.full((17, 23), 0.37, np.float32)
    out = radial_blur(img, 0.2, 7)
    np.testing.assert_allclose(out, 0.37, atol=1e-6)
    assert out.shape == img.shape and out.dtype == np.float32


def test_center_pixel_of_radial_pattern_is_unchanged(rng):
    # Odd sizes put the default centre on a pixel; magnification never moves it.
    img = rng.random((21, 31)).astype(np.float32)
    out = radial_blur(img, 0.5, 9)
    assert out[10, 15] == pytest.approx(img[10, 15], abs=1e-6)
    # An explicit centre is honoured the same way.
    out = radial_blur(img, 0.5, 9, center=(4.0, 7.0))
    assert out[7, 4] == pytest.approx(img[7, 4], abs=1e-6)
    assert not np.allclose(out, img)


def test_linear_ramp_matches_closed_form():
    # f(x) = x - cx; the copy magnified by s reads f((x - cx)/s + cx) = (x - cx)/s, so the blur
    # is (x - cx) * mean(1/s_k) with s_k = linspace(1, 1 + strength, steps).
    h, w, strength, steps = 9, 41, 0.5, 6
    cx = (w - 1) / 2
    ramp = np.tile(np.arange(w, dtype=np.float32) - cx, (h, 1))
    out = radial_blur(ramp, strength, steps)
    expected = ramp * np.mean(1.0 / np.linspace(1, 1 + strength, steps))
    # OpenCV's bilinear remap has 1/32-pixel weights; the ramp's slope is 1 per pixel.
    np.testing.assert_allclose(out, expected, atol=1 / 32 + 1e-5)


def test_channels_are_blurred_independently(rng):
    grey = rng.random((15, 19)).astype(np.float32)
    stacked = np.stack([grey, 2 * grey, 3 * grey, grey, grey], axis=-1)  # 5 channels: split path
    out = radial_blur(stacked, 0.3, 5)
    ref = radial_blur(grey, 0.3, 5)
    np.testing.assert_allclose(out[..., 0], ref, atol=1e-6)
    np.testing.assert_allclose(out[..., 2], 3 * ref, atol=1e-5)


@pytest.mark.parametrize("kwargs", [dict(strength=-0.1, steps=3), dict(strength=0.1, steps=0),
                                    dict(strength=float("nan"), steps=3), dict(strength=0.1, steps=2.5)])
def test_bad_arguments_raise(kwargs):
    with pytest.raises(EventDCError):
        radial_blur(np.zeros((4, 4), np.float32), **kwargs)


def test_bad_shape_raises():
    with pytest.raises(EventDCError):
        radial_blur(np.zeros((4,), np.float32), 0.1, 3)
