"""The rubric: its defaults calibrated on whitted's own renders, right ones that must pass and broken ones."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from whitted.core.image_io import encode_srgb
from whitted.grader.image_metrics import compare, normalise
from whitted.grader.rubric import DEFAULTS, RubricError, judge_image, load_rubric_file, make_rubric

WIDTH = 96  # small for speed; docs/grading.md gives the figures at the goldens' 320 too


@pytest.fixture(scope="module", params=["shadows", "cornell_room"])
def renders(request):
    """The golden (linear float, as the golden EXR holds it) and submissions of one shipped scene."""
    import whitted
    import wrong_tracers
    from conftest import SCENES

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = whitted.load(SCENES / f"{request.param}.usda")
    golden = whitted.render(scene, width=WIDTH).array
    right = {
        "png": encode_srgb(golden),
        "float32": encode_srgb(whitted.render(scene, width=WIDTH, precision="float32").array),
        "spp4": encode_srgb(whitted.render(scene, width=WIDTH, spp=4).array),
        "spp4-seed7": encode_srgb(whitted.render(scene, width=WIDTH, spp=4, seed=7).array),
        "exr": golden.astype(np.float32),
    }
    with wrong_tracers.applied("whitted.tracer.shading.transmittance", wrong_tracers.no_shadows):
        no_shadows = whitted.render(scene, width=WIDTH).array
    broken = {
        "srgb-twice": np.round(wrong_tracers.srgb_twice(golden) * 255).astype(np.uint8),
        "srgb-missing": np.round(wrong_tracers.srgb_missing(golden) * 255).astype(np.uint8),
        "no-shadows": encode_srgb(no_shadows),
    }
    return normalise(golden.astype(np.float32), linear=True), right, broken


def _grade(golden, pixels):
    submitted = normalise(pixels, linear=pixels.dtype == np.float32)
    rubric = make_rubric()
    return judge_image(compare(golden, submitted, pixel_threshold=rubric.pixel_threshold), rubric)


def test_renders_that_differ_only_in_ways_that_are_not_errors_get_full_credit(renders):
    golden, right, _ = renders
    for name, pixels in right.items():
        grade = _grade(golden, pixels)
        assert (grade.level, grade.credit, grade.diagnoses) == ("full", 1.0, []), (name, grade.reasons)
        assert grade.encoding_credit == 1.0


def test_srgb_applied_twice_or_not_at_all_gets_no_credit_and_the_encoding_diagnosis(renders):
    golden, _, broken = renders
    for name in ("srgb-twice", "srgb-missing"):
        grade = _grade(golden, broken[name])
        assert grade.level == "none" and grade.encoding_credit == 0.0, (name, grade.reasons)
        assert [(d["concept"], d["code"], d["evidence"]["explanation"]) for d in grade.diagnoses] == [("encoding", "encoding", name)]


def test_a_missing_shadow_loses_image_credit_without_an_encoding_diagnosis(renders):
    golden, _, broken = renders
    grade = _grade(golden, broken["no-shadows"])
    assert grade.level != "full" and grade.diagnoses == [] and grade.encoding_credit == 1.0
    assert "smoothed_p99" in grade.reasons[0]


def test_a_size_mismatch_nan_pixels_and_transparency_are_findings(renders):
    golden, right, _ = renders
    grade = _grade(golden, right["png"][:, :-1])
    assert grade.level == "none" and "never cropped or resized" in grade.reasons[0]
    exr = right["exr"].copy()
    exr[0, 0] = np.nan
    grade = _grade(golden, exr)
    assert grade.level == "partial" and "1 pixels are NaN or infinite" in " ".join(grade.reasons)
    rgba = np.concatenate([right["png"], np.full(right["png"].shape[:2] + (1,), 128, np.uint8)], axis=2)
    grade = _grade(golden, rgba)
    assert grade.level == "partial" and "alpha channel is not opaque" in " ".join(grade.reasons)


def test_rubric_tables_override_the_defaults_and_are_validated(tmp_path):
    rubric = make_rubric({"partial_credit": 0.25, "full": {"psnr": 40, "share_over": False}}, {"image_weight": 0.7})
    assert rubric.partial_credit == 0.25 and rubric.image_weight == 0.7
    assert rubric.full["psnr"] == 40 and "share_over" not in rubric.full
    assert rubric.full["flip_mean"] == DEFAULTS["full"]["flip_mean"]
    with pytest.raises(RubricError, match="unknown key 'partial_credits' \\(did you mean 'partial_credit'\\?\\)"):
        make_rubric({"partial_credits": 0.5})
    with pytest.raises(RubricError, match="unknown metric 'flip'"):
        make_rubric({"full": {"flip": 0.1}})
    with pytest.raises(RubricError, match="between 0.0 and 1.0"):
        make_rubric({"image_weight": 2})
    with pytest.raises(RubricError, match="must be a number"):
        make_rubric({"full": {"psnr": "high"}})
    path = tmp_path / "rubric.toml"
    path.write_text("[rubric]\npixel_threshold = 0.01\n[rubric.partial]\nflip_mean = 0.2\n")
    assert make_rubric(load_rubric_file(path)).partial["flip_mean"] == 0.2
    path.write_text("pixel_threshold = = 1")
    with pytest.raises(RubricError, match="not TOML"):
        load_rubric_file(path)


def test_a_stricter_rubric_changes_the_verdict(renders):
    golden, right, _ = renders
    rubric = make_rubric({"full": {"psnr": 60}})
    submitted = normalise(right["spp4"], linear=False)
    assert judge_image(compare(golden, submitted, pixel_threshold=rubric.pixel_threshold), rubric).level == "partial"


def test_the_defaults_in_docs_grading_md_are_the_code_s():
    import re
    import tomllib

    from conftest import ROOT

    text = (ROOT / "docs" / "grading.md").read_text()
    (block,) = re.findall(r"```toml\n(.*?)```", text, re.S)
    documented = tomllib.loads(block)["rubric"]
    assert documented.keys() == DEFAULTS.keys()
    for key, value in DEFAULTS.items():
        assert documented[key] == pytest.approx(value, abs=1e-5), key


def test_a_dark_image_that_no_encoding_repairs_gets_no_encoding_diagnosis():
    """A wrong image that one of the encodings merely makes less wrong is a wrong image, not a wrong encoding."""
    from whitted.grader.image_metrics import reference

    rng = np.random.default_rng(1)
    golden = rng.uniform(0.3, 0.9, (24, 32, 3)).astype(np.float32)
    dark = (golden * 0.4).astype(np.float32)  # most light missing: the missing-sRGB repair halves the error but leaves it far
    rubric = make_rubric()
    comparison = compare(reference(normalise(golden, ("R", "G", "B"), linear=False)), normalise(dark, ("R", "G", "B"), linear=False),
                         pixel_threshold=rubric.pixel_threshold)
    grade = judge_image(comparison, rubric)
    assert grade.level == "none"
    assert [d for d in grade.diagnoses if d["code"] == "encoding"] == []
