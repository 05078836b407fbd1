"""Image metrics: explicit normalisation, colour-space-correct CIEDE2000 and FLIP, and the traps refused."""

from __future__ import annotations

import numpy as np
import pytest

from whitted.core.colours import srgb_decode, srgb_encode
from whitted.grader import image_metrics as images
from whitted.grader.image_metrics import Normalised, compare, normalise


def test_normalisation_divides_by_the_largest_code_of_the_stored_type():
    codes8 = np.array([[[0, 128, 255]]], dtype=np.uint8)
    codes16 = np.array([[[0, 32896, 65535]]], dtype=np.uint16)
    assert np.allclose(normalise(codes8, linear=False).srgb, [[[0, 128 / 255, 1]]])
    assert np.allclose(normalise(codes16, linear=False).srgb, normalise(codes8, linear=False).srgb, atol=1e-9)
    linear = np.array([[[0.0, 0.2, 1.0]]], dtype=np.float32)
    assert np.allclose(normalise(linear, linear=True).srgb, srgb_encode(linear))
    with pytest.raises(ValueError, match="int32"):
        normalise(np.zeros((1, 1, 3), dtype=np.int32), linear=False)


def test_grey_is_compared_as_equal_channels_and_alpha_is_split_off():
    grey = normalise(np.full((2, 2, 1), 100, np.uint8), linear=False)
    assert grey.srgb.shape == (2, 2, 3) and np.all(grey.srgb == 100 / 255) and grey.alpha is None
    assert any("grey" in note for note in grey.notes)
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 3] = [[255, 0], [255, 255]]
    got = normalise(rgba, ("R", "G", "B", "A"), linear=False)
    assert got.srgb.shape == (2, 2, 3) and got.alpha.tolist() == [[1.0, 0.0], [1.0, 1.0]]


def test_nan_and_inf_pixels_are_counted_and_compared_as_black():
    linear = np.full((2, 3, 3), 0.5, np.float32)
    linear[0, 0, 1] = np.nan
    linear[1, 2, :] = np.inf
    got = normalise(linear, linear=True)
    assert got.nonfinite == 2 and np.all(np.isfinite(got.srgb)) and np.all(got.srgb[0, 0] == 0)


def _grey(value):
    return np.full((4, 4, 3), value, dtype=np.float64)


def _lab_lightness(encoded: float) -> float:
    y = float(srgb_decode(np.float64(encoded)))
    f = np.cbrt(y) if y > (6 / 29) ** 3 else y / (3 * (6 / 29) ** 2) + 4 / 29
    return 116 * f - 16


def test_ciede2000_decodes_srgb_and_works_on_the_0_to_100_scale():
    """For greys CIEDE2000 reduces to |dL| / S_L: a hand computation that fails on linear input or on Lab in 0-1."""
    a, b = 0.5, 0.6
    la, lb = _lab_lightness(a), _lab_lightness(b)
    mean = (la + lb) / 2
    s_l = 1 + 0.015 * (mean - 50) ** 2 / np.sqrt(20 + (mean - 50) ** 2)
    got = images.ciede2000(_grey(a), _grey(b))
    assert got.shape == (4, 4) and np.allclose(got, abs(lb - la) / s_l, atol=2e-3)
    assert np.allclose(images.ciede2000(_grey(0.0), _grey(1.0)), 100, atol=0.01)


def test_flip_takes_rgb_only_and_scores_identical_images_zero():
    rng = np.random.default_rng(3)
    ref = rng.random((16, 16, 3))
    mean, error_map = images.flip(ref, ref)
    assert mean == 0 and error_map.shape == (16, 16)
    mean, _ = images.flip(ref, np.clip(ref + 0.2, 0, 1))
    assert 0 < mean < 1
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        images.flip(np.zeros((4, 4, 4)), np.zeros((4, 4, 4)))


def test_psnr_and_the_share_of_pixels_over_a_threshold():
    ref = _grey(0.5)
    test = ref.copy()
    test[0, 0, 2] = 0.6  # one channel of one pixel
    test[1, 1, :] = 0.51  # under the threshold
    assert images.psnr(ref, ref) == float("inf")
    mse = (0.01 + 3 * 0.0001) / 48
    assert images.psnr(ref, test) == pytest.approx(10 * np.log10(1 / mse))
    assert images.share_over(ref, test, 0.02) == pytest.approx(1 / 16)


def test_smoothing_forgives_edges_but_not_regions():
    ref = np.zeros((32, 32, 3))
    ref[:, 16:] = 1.0
    edge = ref.copy()
    edge[:, 15] = srgb_encode(0.5)  # an anti-aliased edge column: half covered, in linear light
    region = ref.copy()
    region[4:12, 20:28] = 0.3  # a missing highlight or an added shadow

    def p99(metric, test):
        return np.percentile(metric(ref, test), 99)

    assert p99(images.smoothed_ciede2000, edge) < p99(images.ciede2000, edge) / 3
    assert p99(images.smoothed_ciede2000, region) > p99(images.ciede2000, region) / 2 > 10


def _as_normalised(srgb):
    return Normalised(np.asarray(srgb, np.float64), None, 0, ())


def test_a_size_mismatch_is_a_finding_never_a_crop():
    got = compare(_as_normalised(np.zeros((6, 8, 3))), _as_normalised(np.zeros((6, 7, 3))), pixel_threshold=0.02)
    assert got.size_mismatch == ((8, 6), (7, 6)) and got.ciede2000_mean is None and got.flip_mean is None


def test_the_encoding_hypotheses_name_srgb_applied_twice_or_not_at_all():
    rng = np.random.default_rng(5)
    linear = rng.random((24, 24, 3)) ** 2
    golden = _as_normalised(srgb_encode(linear))
    assert compare(golden, _as_normalised(srgb_encode(srgb_encode(linear))), pixel_threshold=0.02).encoding == "srgb-twice"
    assert compare(golden, _as_normalised(linear), pixel_threshold=0.02).encoding == "srgb-missing"
    assert compare(golden, golden, pixel_threshold=0.02).encoding == "as-written"


def test_only_differing_pixels_are_converted_and_compared_and_the_result_is_the_same():
    """The shortcuts of compare (equal pixels share the golden's Lab and a difference of 0; an image equal to its
    golden has a FLIP of 0) give what converting and comparing every pixel gives."""
    rng = np.random.default_rng(7)
    golden = rng.random((12, 16, 3))
    test = golden.copy()
    test[3:7, 2:9] = rng.random((4, 7, 3))  # a region wrong, the rest equal
    full_lab = images.srgb_to_lab(test)
    beside = images.lab_beside(test, golden, images.srgb_to_lab(golden))
    assert np.allclose(beside, full_lab, rtol=0, atol=1e-12)
    golden_lab = images.srgb_to_lab(golden)
    import colour

    expected = colour.delta_E(golden_lab, full_lab, method="CIE 2000")
    got = images.delta_e2000(golden_lab, full_lab)
    assert got.shape == (12, 16) and np.allclose(got, expected, rtol=0, atol=1e-12)
    assert np.count_nonzero(got) == 28  # exactly the wrong region
    assert not images.delta_e2000(golden_lab, golden_lab).any()
    same = compare(images.reference(Normalised(golden, None, 0, ())), Normalised(golden.copy(), None, 0, ()), pixel_threshold=1 / 255)
    assert same.flip_mean == 0.0 == images.flip(golden, golden.copy())[0] and same.ciede2000_mean == 0.0
    changed = compare(images.reference(Normalised(golden, None, 0, ())), Normalised(test, None, 0, ()), pixel_threshold=1 / 255)
    assert changed.flip_mean == pytest.approx(images.flip(golden, test)[0]) and changed.flip_mean > 0
    assert changed.ciede2000_mean == pytest.approx(float(expected.mean()), abs=1e-12)
