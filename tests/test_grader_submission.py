"""Reading a student's submission as untrusted data: every hostile case gives a line, never a crash."""

from __future__ import annotations

import json
import os
import struct
import zipfile
import zlib

import numpy as np
import pytest

from whitted.core.image_io import write_image
from whitted.grader import image_files, submission as sub
from whitted.grader.submission import case_image, case_tree, extra_files, read_submission, student_entries


@pytest.fixture(scope="module")
def tree_text():
    """A valid snapshot of pixel (4, 3) of a tiny scene, traced by whitted itself."""
    import whitted
    from conftest import make_ir

    scene = make_ir(spheres=[((0, 0, 0), 1.0, 0)], lights=[("point", (2, 3, 4), (1, 1, 1))], width=8, height=6)
    return whitted.trace(scene, pixel=(4, 3)).to_json()


def png_bytes(tmp_path, pixels=None, name="a.png") -> bytes:
    pixels = np.full((6, 8, 3), 0.25) if pixels is None else pixels
    return write_image(tmp_path / name, pixels).read_bytes()


def reasons(problems) -> str:
    return "\n".join(str(p) for p in problems)


def test_a_folder_reads_images_and_trees(tmp_path, tree_text):
    folder = tmp_path / "alice"
    folder.mkdir()
    (folder / "c1.png").write_bytes(png_bytes(tmp_path))
    (folder / "c1.px4_3.tree.json").write_text(tree_text)
    (folder / "notes.txt").write_text("hello")
    got = read_submission(folder)
    assert got.student == "alice" and got.error is None and got.problems == []
    image, problems = case_image(got, "c1")
    assert problems == [] and image.pixels.dtype == np.uint8 and image.pixels.shape == (6, 8, 3)
    tree, problems = case_tree(got, "c1", (4, 3))
    assert problems == [] and tree["version"] == 1
    assert [p.name for p in extra_files(got, {"c1.png", "c1.px4_3.tree.json"})] == ["notes.txt"]


def test_missing_and_empty_files_are_lines(tmp_path):
    folder = tmp_path / "bob"
    folder.mkdir()
    (folder / "c1.png").write_bytes(b"")
    (folder / "c1.px4_3.tree.json").write_text("  \n")
    got = read_submission(folder)
    image, problems = case_image(got, "c1")
    assert image is None and "empty" in reasons(problems)
    tree, problems = case_tree(got, "c1", (4, 3))
    assert tree is None and "empty" in reasons(problems)
    image, problems = case_image(got, "c2")
    assert image is None and "missing" in reasons(problems)
    tree, problems = case_tree(got, "c2", (1, 1))
    assert tree is None and "missing" in reasons(problems) and "c2.px1_1.tree.json" in reasons(problems)


@pytest.mark.parametrize("damage", ["truncated", "corrupt", "wrong-format"])
def test_broken_images_are_refused_in_words(tmp_path, damage):
    good_png = png_bytes(tmp_path)
    good_exr = write_image(tmp_path / "a.exr", np.full((6, 8, 3), 0.25)).read_bytes()
    for data, suffix in ((good_png, ".png"), (good_exr, ".exr")):
        if damage == "truncated":
            data = data[: len(data) // 2]
        elif damage == "corrupt":
            data = data[:40] + bytes(len(data) - 40)
        else:
            data = good_exr if suffix == ".png" else good_png
        with pytest.raises(image_files.ImageFileError) as caught:
            image_files.decode_image(data, suffix)
        assert str(caught.value)
        assert "whitted-grade-" not in str(caught.value)  # no private temporary path in the student's line


def _png_header_only(width: int, height: int) -> bytes:
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def test_a_declared_huge_size_is_refused_before_decoding(monkeypatch):
    import OpenImageIO as oiio

    reads = []
    original = oiio.ImageInput.read_image
    monkeypatch.setattr(oiio.ImageInput, "read_image", lambda self, *a: reads.append(a) or original(self, *a))
    with pytest.raises(image_files.ImageFileError, match=r"declares 5000 x 5000 pixels; the limit is 16777216"):
        image_files.decode_image(_png_header_only(5000, 5000), ".png")
    assert reads == []


def test_rgba_grey_and_16_bit_images_decode_in_their_stored_type(tmp_path):
    import OpenImageIO as oiio

    for channels, fmt, dtype in ((4, oiio.UINT8, np.uint8), (1, oiio.UINT8, np.uint8), (3, oiio.UINT16, np.uint16)):
        path = tmp_path / f"x{channels}.png"
        out = oiio.ImageOutput.create(str(path))
        out.open(str(path), oiio.ImageSpec(8, 6, channels, fmt))
        out.write_image(np.zeros((6, 8, channels), dtype=dtype))
        out.close()
        image = image_files.decode_image(path.read_bytes(), ".png")
        assert image.pixels.dtype == dtype and image.pixels.shape == (6, 8, channels)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("{not json", "not JSON"),
        ("[" * 5000 + "]" * 5000, "nested deeper than"),
        ('{"format": "whitted-ray-tree", "version": 2, "probes": []}', "format version 2; the grader reads version 1"),
        ('{"format": "whitted-ray-tree", "version": 1e999}', "too large"),
        ("\xff\xfe", "not UTF-8"),
    ],
)
def test_malformed_snapshots_are_lines(tmp_path, text, expected):
    folder = tmp_path / "carol"
    folder.mkdir()
    (folder / "c1.px4_3.tree.json").write_bytes(text.encode("latin-1") if text.startswith("\xff") else text.encode())
    tree, problems = case_tree(read_submission(folder), "c1", (4, 3))
    assert tree is None and expected in reasons(problems), reasons(problems)


def test_a_huge_snapshot_is_refused_without_parsing(tmp_path, monkeypatch):
    from whitted.core import trace_format

    monkeypatch.setattr(trace_format, "MAX_BYTES", 100)
    monkeypatch.setattr(trace_format, "loads", lambda *a: pytest.fail("parsed a snapshot over the limit"))
    folder = tmp_path / "dave"
    folder.mkdir()
    (folder / "c1.px4_3.tree.json").write_text(json.dumps({"pad": "x" * 200}))
    tree, problems = case_tree(read_submission(folder), "c1", (4, 3))
    assert tree is None and "snapshot limit of 100 bytes" in reasons(problems)


def test_a_symlink_out_of_the_submission_is_never_followed(tmp_path):
    secret = tmp_path / "secret.png"
    secret.write_bytes(png_bytes(tmp_path))
    folder = tmp_path / "eve"
    folder.mkdir()
    os.symlink(secret, folder / "c1.png")
    os.symlink(tmp_path, folder / "escape")
    got = read_submission(folder)
    assert "c1.png" not in got.files
    assert "c1.png: refused: a symbolic link" in reasons(got.problems)
    assert "escape: refused: a symbolic link" in reasons(got.problems)
    os.symlink(folder, tmp_path / "linked")
    assert read_submission(tmp_path / "linked").error.startswith("the submission is a symbolic link")
    assert tmp_path / "linked" in student_entries(tmp_path)  # listed, so that it gets its line


def test_names_that_differ_only_in_case_are_ambiguous(tmp_path):
    folder = tmp_path / "frank"
    folder.mkdir()
    data = png_bytes(tmp_path)
    (folder / "c1.png").write_bytes(data)
    (folder / "C1.png").write_bytes(data)
    (folder / "C2.png").write_bytes(data)
    got = read_submission(folder)
    image, problems = case_image(got, "c1")
    assert image is None and "C1.png and c1.png differ only in case" in reasons(problems)
    image, problems = case_image(got, "c2")
    assert image is not None and "read C2.png as c2.png" in reasons(problems)


def _zip(path, members: dict[str, bytes], compression=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(path, "w", compression) as archive:
        for name, data in members.items():
            archive.writestr(zipfile.ZipInfo(name) if name.endswith("/") else name, data)
    return path


def test_a_zip_is_read_in_memory_with_one_wrapping_folder(tmp_path, tree_text):
    path = _zip(tmp_path / "grace.zip", {"grace/c1.png": png_bytes(tmp_path), "grace/c1.px4_3.tree.json": tree_text.encode()})
    got = read_submission(path)
    assert got.student == "grace" and got.error is None and sorted(got.files) == ["c1.png", "c1.px4_3.tree.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "grace.zip"]  # nothing extracted


def test_a_zip_with_escaping_names_is_refused_per_member(tmp_path):
    path = tmp_path / "heidi.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("../evil.png", b"x")
        archive.writestr("/etc/evil.png", b"x")
        archive.writestr("a/../../evil.png", b"x")
        link = zipfile.ZipInfo("c1.png")
        link.external_attr = (0o120777) << 16
        archive.writestr(link, "/etc/passwd")
        archive.writestr("c2.png", png_bytes(tmp_path))
    got = read_submission(path)
    text = reasons(got.problems)
    assert "../evil.png: refused: a name with '..'" in text
    assert "/etc/evil.png: refused: an absolute name" in text
    assert "a/../../evil.png: refused" in text
    assert "c1.png: refused: a symbolic link" in text
    assert list(got.files) == ["c2.png"]
    assert not (tmp_path.parent / "evil.png").exists()


def test_a_zip_bomb_is_stopped_while_inflating(tmp_path, monkeypatch):
    path = _zip(tmp_path / "ivan.zip", {"c1.png": bytes(8 * 1024 * 1024), "c2.png": b"small"})
    got = read_submission(path)
    assert "c1.png: refused: compressed more than 200 to 1" in reasons(got.problems)
    assert list(got.files) == ["c2.png"]
    monkeypatch.setattr(sub, "MAX_FILE_BYTES", 1024 * 1024)
    monkeypatch.setattr(sub, "MAX_RATIO", 10**9)
    got = read_submission(_zip(tmp_path / "judy.zip", {"c1.png": bytes(3 * 1024 * 1024)}, zipfile.ZIP_STORED))
    assert "inflates past the limit of 1 MiB per file" in reasons(got.problems)


def test_a_zip_that_lies_about_its_sizes_is_still_bounded(tmp_path, monkeypatch):
    """The limit applies to the bytes inflated, not to the sizes the central directory declares."""
    monkeypatch.setattr(sub, "MAX_FILE_BYTES", 1024 * 1024)
    path = _zip(tmp_path / "kim.zip", {"c1.png": bytes(2 * 1024 * 1024)})
    raw = bytearray(path.read_bytes())
    central = raw.rfind(b"PK\x01\x02")
    struct.pack_into("<I", raw, central + 24, 10)  # declared uncompressed size: 10 bytes
    path.write_bytes(bytes(raw))
    got = read_submission(path)
    assert "c1.png" not in got.files and got.problems, reasons(got.problems)


def test_a_corrupt_zip_is_one_line(tmp_path):
    path = tmp_path / "leo.zip"
    path.write_bytes(b"PK\x03\x04 not really a zip")
    got = read_submission(path)
    assert got.error.startswith("not a readable zip file") and got.files == {}


def test_too_many_files_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(sub, "MAX_MEMBERS", 3)
    got = read_submission(_zip(tmp_path / "mia.zip", {f"f{i}.png": b"x" for i in range(5)}))
    assert "the limit is 3" in got.error


def test_archiver_metadata_is_skipped_and_a_repeated_member_is_a_line(tmp_path):
    data = png_bytes(tmp_path)
    path = tmp_path / "nina.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("nina/c1.png", data)
        archive.writestr("__MACOSX/nina/._c1.png", b"\0\5\26\7")
        archive.writestr("nina/.DS_Store", b"\0")
    got = read_submission(path)
    assert list(got.files) == ["c1.png"] and got.problems == []
    with pytest.warns(UserWarning, match="Duplicate name"):
        with zipfile.ZipFile(path, "w") as archive:
            archive.writestr("c1.png", data)
            archive.writestr("c1.png", b"second")
    got = read_submission(path)
    assert got.files["c1.png"] == data and "a second member of the same name" in reasons(got.problems)
