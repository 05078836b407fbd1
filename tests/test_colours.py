"""The sRGB transfer function (IEC 61966-2-1) against colour-science's, and what loading it costs."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from conftest import ROOT
from whitted.core import colours
from whitted.core.image_io import encode_srgb


@pytest.fixture(scope="module")
def colour_science():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # it announces every optional dependency it lacks
        import colour
    return colour


def test_encoding_is_colour_sciences_to_the_bit(colour_science):
    # A dense grid of [0, 1] and the neighbourhood of the segment's threshold.
    threshold = colours.LINEAR_THRESHOLD
    linear = np.concatenate([np.linspace(0.0, 1.0, 2**20 + 1), np.nextafter(threshold, [0.0, 1.0]), [threshold]])
    expected = colour_science.cctf_encoding(linear, function="sRGB")
    np.testing.assert_array_equal(colours.srgb_encode(linear), expected)
    for bits in (8, 16):  # hence every PNG code whitted writes is the code it wrote before
        top = 2**bits - 1
        np.testing.assert_array_equal(encode_srgb(linear, bits), np.round(expected * top))


def test_decoding_matches_colour_science(colour_science):
    encoded = np.linspace(0.0, 1.0, 2**20 + 1)
    # colour-science puts the straight segment's end at encode(0.0031308) = 0.0404499...,
    # the standard at 0.04045; between the two the branches differ by at most 2.4e-9.
    np.testing.assert_allclose(colours.srgb_decode(encoded), colour_science.cctf_decoding(encoded, function="sRGB"), rtol=0, atol=3e-9)
    for bits in (8, 16):  # no 8- or 16-bit code falls between the two thresholds
        codes = np.arange(2**bits) / (2**bits - 1)
        np.testing.assert_array_equal(colours.srgb_decode(codes), colour_science.cctf_decoding(codes, function="sRGB"))


def test_standard_values_clipping_and_dtypes():
    assert colours.srgb_encode(0.18) == pytest.approx(0.4613561295004416, abs=1e-15)
    assert colours.srgb_decode(0.5) == pytest.approx(0.21404114048223255, abs=1e-15)
    assert colours.srgb_encode(0.001) == pytest.approx(0.01292, abs=1e-15)  # the straight segment
    assert colours.srgb_decode(0.02) == pytest.approx(0.02 / 12.92, abs=1e-15)
    np.testing.assert_allclose(colours.srgb_encode([-1.0, 2.0, np.float32(1.0)]), [0.0, 1.0, 1.0], rtol=0, atol=1e-15)
    assert colours.srgb_encode(np.zeros((2, 3, 3), np.float32)).dtype == np.float64
    assert colours.srgb_decode(np.full((4, 3), 0.5, np.float32)).dtype == np.float32
    values = np.linspace(0.0, 1.0, 10001)
    np.testing.assert_allclose(colours.srgb_decode(colours.srgb_encode(values)), values, atol=1e-12)
    assert colours.srgb_hex((1.0, 0.18, 0.0)) == "#ff7600"


def test_the_image_writers_and_drawings_load_no_colour_library():
    code = (
        "import sys; import whitted.core.image_io, whitted.simulation.svg, whitted.simulation.ply;"
        "assert 'colour' not in sys.modules, 'colour-science was imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
