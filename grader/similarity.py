"""Similar submissions: pairs of students whose files say they were not made independently. For the instructor only.

A finding never changes a score; it is a field of both students'
``feedback.json`` (``similar``), a column of ``grades.csv`` and of the class
page, and a note on both students' pages, naming the other student and the
evidence. Two kinds of evidence (``docs/grading.md``, "Similar submissions"):

* **identical files**: the same bytes (SHA-256) handed in by both, for a
  case's image or tree. A file with the golden's own bytes is no evidence
  (whitted's own writer makes it for anyone whose tracer is right), nor is an
  image whose pixels do not leave the golden's (below): any right tracer with
  the golden's sampling makes it.
* **identical images**: in every case both handed in an image for, the two
  images have the same 8-bit codes in every channel of every pixel (an EXR
  encoded with the sRGB curve and rounded as its PNG would be), and together
  they leave the golden in at least :data:`DISTINCT_PIXELS` pixels (a channel
  off by more than :data:`OFF_LEVELS` of 255). A re-saved copy (another PNG
  encoder, compression, metadata, 16 bits, or the EXR of the same values) has
  other bytes but the same codes.

Why every case and not the ones that look alike: two images that are right
are both the golden, and two images with the same bug can be the same too.
Measured on the demo class, whitted's own tracer and the independent one
with the same bug (no shadows, sRGB twice, unweighted reflection, only the
first light) make images whose codes are equal in the simple cases and leave
the golden in the same thousands of pixels the same way; what tells them
apart is rounding: a handful of pixels a level apart (1 to 28 per case, over
the assignment always some). A copy has none. So a pair is flagged only when
no case shows the difference that independent renders show.

Each student's submission is summarised once, when it is graded, as a
*signature* stored in their ``feedback.json`` (a rerun that reuses the
student reuses it): the SHA-256 of each case's files and, per case, the
SHA-256 of the image's 8-bit codes and how many of its pixels leave the
golden. The class's pairs are found from the signatures alone.
"""

from __future__ import annotations

import hashlib
from itertools import combinations
from pathlib import Path

import numpy as np

from .submission import IMAGE_SUFFIXES, tree_name

OFF_LEVELS = 3.0
"""A pixel leaves the golden when a channel differs by more than this many levels of 255 (above 8-bit rounding,
0.5, and the float32 renders' differences)."""
DISTINCT_PIXELS = 10
"""Identical images are evidence only when they leave the golden in at least this many pixels together."""


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def expected_names(golden) -> dict[str, str]:
    """Lower-cased file name -> the name the assignment asks for, for every case's image and tree."""
    names = {}
    for case in golden.cases:
        for suffix in IMAGE_SUFFIXES:
            names[f"{case.name}{suffix}"] = f"{case.name}{suffix}"
        for probe in case.probes:
            names[tree_name(case.name, probe).lower()] = tree_name(case.name, probe)
    return {k.lower(): v for k, v in names.items()}


def image_codes_digest(srgb: np.ndarray) -> str:
    """The SHA-256 of an sRGB image's 8-bit codes (rounded), with its size: equal for the same pixels however saved."""
    codes = np.round(np.clip(np.asarray(srgb, np.float64), 0.0, 1.0) * 255.0).astype(np.uint8)
    return _sha(f"{codes.shape[0]}x{codes.shape[1]}x{codes.shape[2]}:".encode() + np.ascontiguousarray(codes).tobytes())


def off_golden(srgb: np.ndarray, golden_srgb: np.ndarray) -> int:
    """How many pixels of ``srgb`` leave the golden's (a channel off by more than :data:`OFF_LEVELS`); all of them when
    the sizes differ."""
    srgb, golden_srgb = np.asarray(srgb), np.asarray(golden_srgb)
    if srgb.shape != golden_srgb.shape:
        return int(srgb.shape[0] * srgb.shape[1])
    return int((np.abs(srgb - golden_srgb).max(axis=2) * 255.0 > OFF_LEVELS).sum())


def signature(submission, golden, assets: dict) -> dict:
    """What :func:`find_similar` needs of one student: ``{"files": {name: sha256}, "images": {case: {"codes", "off_golden"}}}``.

    ``files`` holds the cases' images and trees handed in (by the assignment's spelling of their names);
    ``images`` each graded image, from ``assets`` (what :func:`whitted.grader.grade.grade_read_submission` fills)."""
    names = expected_names(golden)
    files = {names[n.lower()]: _sha(data) for n, data in sorted(submission.files.items()) if n.lower() in names}
    images = {}
    for case in golden.cases:
        drawn = assets.get(case.name) or {}
        if drawn.get("submitted") is None:
            continue
        images[case.name] = {"codes": image_codes_digest(drawn["submitted"]), "off_golden": off_golden(drawn["submitted"], case.reference.srgb)}
    return {"files": files, "images": images}


def golden_digests(golden) -> dict[str, str]:
    """Name (as a student hands it in) -> SHA-256 of the golden folder's own file of that case (its PNG, EXR and trees)."""
    from .golden import read_manifest

    folder = Path(golden.folder)
    found = {}
    for entry in read_manifest(folder)["cases"]:
        if not isinstance(entry, dict) or entry.get("status", "ok") != "ok":
            continue
        outputs = entry.get("outputs") or {}
        wanted = {f"{entry['name']}.{kind}": outputs.get(kind) for kind in ("png", "exr")}
        for key, file in (outputs.get("trees") or {}).items():
            x, _, y = str(key).partition(",")
            wanted[f"{entry['name']}.px{x}_{y}.tree.json"] = file
        for name, file in wanted.items():
            path = folder / str(file) if file else None
            if path is not None and path.is_file() and path.parent == folder:
                found[name] = _sha(path.read_bytes())
    return found


def find_similar(results: list[dict], golden_files: dict[str, str]) -> dict[str, list[dict]]:
    """Student -> their similar submissions, each ``{"student", "identical_files", "identical_images", "cases"}``
    (the other student; the names of the files both handed in with the same bytes; whether the images are identical
    in every case both handed in; the cases whose images are identical and leave the golden, with ``off_golden``,
    the pixels that do). Only flagged pairs; students without a signature are skipped."""
    signed = {r["student"]: r["signature"] for r in results if isinstance(r.get("signature"), dict)}
    pairs: dict[tuple[str, str], dict] = {}

    def pair(a: str, b: str) -> dict:
        return pairs.setdefault((a, b) if a < b else (b, a), {"files": set(), "images": False, "cases": []})

    # Identical files, by content, that are not the golden's own nor an image at the golden's pixels.
    by_digest: dict[tuple[str, str], list[str]] = {}
    for student, sig in signed.items():
        for name, digest in sig.get("files", {}).items():
            if golden_files.get(name) == digest:
                continue
            case, dot, suffix = name.rpartition(".")
            if "." + suffix in IMAGE_SUFFIXES and sig.get("images", {}).get(case, {}).get("off_golden", 0) < DISTINCT_PIXELS:
                continue
            by_digest.setdefault((name, digest), []).append(student)
    for (name, _), students in by_digest.items():
        for a, b in combinations(sorted(students), 2):
            pair(a, b)["files"].add(name)

    # Identical images in every case both handed in, leaving the golden together in DISTINCT_PIXELS pixels or more.
    candidates: set[tuple[str, str]] = set()
    by_codes: dict[tuple[str, str], list[str]] = {}
    for student, sig in signed.items():
        for case, image in sig.get("images", {}).items():
            if image.get("off_golden", 0) > 0:
                by_codes.setdefault((case, image["codes"]), []).append(student)
    for students in by_codes.values():
        candidates.update(combinations(sorted(students), 2))
    for a, b in sorted(candidates):
        mine, theirs = signed[a].get("images", {}), signed[b].get("images", {})
        common = sorted(set(mine) & set(theirs))
        if any(mine[c]["codes"] != theirs[c]["codes"] for c in common):
            continue
        off = [(c, int(mine[c]["off_golden"])) for c in common if mine[c]["off_golden"] > 0]
        if sum(n for _, n in off) >= DISTINCT_PIXELS:
            found = pair(a, b)
            found["images"] = True
            found["cases"] = [{"case": c, "off_golden": n} for c, n in off]

    similar: dict[str, list[dict]] = {}
    for (a, b), found in sorted(pairs.items()):
        if not found["files"] and not found["images"]:
            continue
        for me, other in ((a, b), (b, a)):
            similar.setdefault(me, []).append({
                "student": other,
                "identical_files": sorted(found["files"]),
                "identical_images": found["images"],
                "cases": found["cases"],
            })
    return {student: sorted(found, key=lambda f: f["student"]) for student, found in similar.items()}


def evidence_text(finding: dict) -> str:
    """One finding in words, for the pages: what the two submissions share."""
    parts = []
    files = finding["identical_files"]
    if files:
        shown = ", ".join(files[:4]) + (f" and {len(files) - 4} more" if len(files) > 4 else "")
        parts.append(f"{len(files)} identical file{'s' if len(files) != 1 else ''} ({shown})")
    if finding["identical_images"]:
        off = ", ".join(f"{c['case']} {c['off_golden']}" for c in finding["cases"][:4])
        more = f" and {len(finding['cases']) - 4} more cases" if len(finding["cases"]) > 4 else ""
        parts.append(f"the same pixels in every image both handed in, off the golden in the same pixels the same way "
                     f"(pixels off the golden: {off}{more})")
    return "; ".join(parts)
