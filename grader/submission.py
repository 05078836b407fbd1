"""One student's submission, read as untrusted data: a folder or a ``.zip``, into memory, with limits.

A submission holds, per case, ``<case>.png`` (or ``<case>.exr``) and one
``<case>.px<X>_<Y>.tree.json`` per probe pixel (docs/submitting.md). Everything
here reads bytes and never executes, extracts or follows anything:

* a folder is walked with ``lstat``; symbolic links (to anything, inside or
  outside the submission), devices and FIFOs are refused, never followed;
* a zip is read member by member in memory: absolute names, ``..`` parts,
  links, encrypted members, more than :data:`MAX_MEMBERS` members, a member
  over :data:`MAX_FILE_BYTES` or compressed more than :data:`MAX_RATIO` to 1,
  or a total over :data:`MAX_TOTAL_BYTES` are refused (the sizes are checked
  on the bytes actually inflated, not on what the zip declares);
* files may sit at the top or inside one wrapping folder (a zipped folder);
  deeper files and names that differ only in case are refused with a line;
  what archivers add on their own (``__MACOSX/``, ``._*``, ``.DS_Store``) is skipped.

Each refusal becomes a :class:`Problem` naming the file and the reason in
words; reading never raises for anything a student can put in a submission.
"""

from __future__ import annotations

import os
import re
import stat
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest file read (64 MiB, the snapshot reader's own limit; a 4096 x 4096 PNG is far smaller)."""
MAX_TOTAL_BYTES = 256 * 1024 * 1024
"""Largest submission, all files together (256 MiB)."""
MAX_MEMBERS = 2000
"""Most files (or zip members) one submission may hold."""
MAX_RATIO = 200
"""Largest compression ratio of a zip member over 1 MiB inflated (PNG and EXR do not compress; JSON trees about 10:1)."""
RATIO_FLOOR = 1024 * 1024
"""Members smaller than this (inflated) are not held to :data:`MAX_RATIO`: a tiny file of zeros is no bomb."""

IMAGE_SUFFIXES = (".png", ".exr")
TREE_PATTERN = re.compile(r"^(?P<case>[a-z0-9_-]+)\.px(?P<x>\d{1,6})_(?P<y>\d{1,6})\.tree\.json$")


@dataclass(frozen=True)
class Problem:
    """A line about one file of a submission: ``name`` as the student wrote it, the ``reason`` in words."""

    name: str
    reason: str

    def __str__(self) -> str:
        return f"{self.name}: {self.reason}"


@dataclass
class Submission:
    """The regular files of one submission, in memory.

    ``files`` maps a file name (no folder, as the student spelled it) to its
    bytes; ``problems`` lists what was refused while reading, and ``error``
    is set when nothing could be read at all (a corrupt zip, say).
    """

    student: str
    files: dict[str, bytes] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)
    error: str | None = None

    def lookup(self, name: str) -> tuple[bytes | None, str | None]:
        """The bytes of the file ``name`` and a note, or ``None`` and the reason it is not usable.

        An exact name wins. Otherwise one file whose name differs only in case
        is taken, with a note saying so; two or more such files are ambiguous
        and none is taken.
        """
        if name in self.files and not self._case_twins(name):
            return self.files[name], None
        twins = sorted(n for n in self.files if n.lower() == name.lower())
        if len(twins) > 1:
            return None, f"refused: {' and '.join(twins)} differ only in case, so which one is {name} is ambiguous"
        if len(twins) == 1:
            return self.files[twins[0]], f"read {twins[0]} as {name} (names are case-sensitive; please use {name})"
        return None, None

    def _case_twins(self, name: str) -> bool:
        return sum(1 for n in self.files if n.lower() == name.lower()) > 1


def read_submission(path: str | os.PathLike, student: str | None = None) -> Submission:
    """Read the submission at ``path`` (a folder or a ``.zip`` file); never raises for its contents."""
    path = Path(path)
    student = student or (path.stem if path.suffix.lower() == ".zip" else path.name)
    submission = Submission(student)
    try:
        mode = os.lstat(path).st_mode
    except OSError as exc:
        submission.error = f"cannot read the submission: {exc.strerror or exc}"
        return submission
    if stat.S_ISLNK(mode):
        submission.error = "the submission is a symbolic link; links are never followed"
    elif stat.S_ISDIR(mode):
        _read_folder(path, submission)
    elif stat.S_ISREG(mode) and path.suffix.lower() == ".zip":
        _read_zip(path, submission)
    else:
        submission.error = "a submission must be a folder or a .zip file"
    return submission


def student_entries(folder: str | os.PathLike) -> list[Path]:
    """The submissions in ``folder``: its sub-folders and ``.zip`` files (hidden names skipped), sorted by name.

    Symbolic links are listed too, so that each is refused with a line rather than silently skipped.
    """
    entries = []
    for entry in sorted(Path(folder).iterdir(), key=lambda p: p.name):
        if entry.name.startswith("."):
            continue
        if entry.is_symlink() or entry.is_dir() or entry.suffix.lower() == ".zip":
            entries.append(entry)
    return entries


# --------------------------------------------------------------------------- folders


def _read_folder(root: Path, submission: Submission) -> None:
    """Regular files at the top of ``root`` or inside one wrapping folder; nothing followed."""
    entries = _scan_folder(root, submission, "")
    files = [(name, p) for name, p, is_dir in entries if not is_dir]
    folders = [(name, p) for name, p, is_dir in entries if is_dir]
    if not files and len(folders) == 1:
        prefix, inner = folders[0]
        entries = _scan_folder(inner, submission, prefix + "/")
        files = [(name, p) for name, p, is_dir in entries if not is_dir]
        folders = [(name, p) for name, p, is_dir in entries if is_dir]
    for name, _ in folders:
        submission.problems.append(Problem(name + "/", "ignored: files must be at the top of the submission (or in one folder)"))
    total = 0
    for name, file_path in files:
        if len(submission.files) >= MAX_MEMBERS:
            submission.problems.append(Problem(name, f"ignored: a submission holds at most {MAX_MEMBERS} files"))
            continue
        data, reason = _read_regular(file_path, total)
        if reason:
            submission.problems.append(Problem(name, reason))
            continue
        total += len(data)
        submission.files[PurePosixPath(name).name] = data


def _scan_folder(folder: Path, submission: Submission, prefix: str) -> list[tuple[str, Path, bool]]:
    """``(shown name, path, is_folder)`` of the regular files and folders in ``folder``; others refused here."""
    out = []
    try:
        names = sorted(os.listdir(folder))
    except OSError as exc:
        submission.error = f"cannot list {prefix or 'the submission'}: {exc.strerror or exc}"
        return out
    for name in names[: MAX_MEMBERS + 1]:
        entry = folder / name
        shown = prefix + name
        try:
            mode = os.lstat(entry).st_mode
        except OSError as exc:
            submission.problems.append(Problem(shown, f"cannot read: {exc.strerror or exc}"))
            continue
        if stat.S_ISLNK(mode):
            submission.problems.append(Problem(shown, "refused: a symbolic link (links are never followed; hand in the file itself)"))
        elif stat.S_ISDIR(mode):
            if not name.startswith("."):
                out.append((shown, entry, True))
        elif stat.S_ISREG(mode):
            if not _metadata(name):
                out.append((shown, entry, False))
        else:
            submission.problems.append(Problem(shown, "refused: not a regular file"))
    return out


def _read_regular(path: Path, total: int) -> tuple[bytes | None, str | None]:
    """The bytes of a regular file opened without following a link, within the size limits."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        return None, f"cannot read: {exc.strerror or exc}"
    with os.fdopen(fd, "rb") as stream:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None, "refused: not a regular file"
        data = stream.read(MAX_FILE_BYTES + 1)
    return _size_check(data, total)


def _size_check(data: bytes, total: int) -> tuple[bytes | None, str | None]:
    if len(data) > MAX_FILE_BYTES:
        return None, f"refused: larger than the limit of {MAX_FILE_BYTES // (1024 * 1024)} MiB per file"
    if total + len(data) > MAX_TOTAL_BYTES:
        return None, f"refused: the submission passes the limit of {MAX_TOTAL_BYTES // (1024 * 1024)} MiB in all"
    return data, None


# --------------------------------------------------------------------------- zips


def _read_zip(path: Path, submission: Submission) -> None:
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            if len(members) > MAX_MEMBERS:
                submission.error = f"the zip holds {len(members)} members; the limit is {MAX_MEMBERS}"
                return
            accepted = [m for m in members if not _metadata(m.filename) and _zip_member_ok(m, submission)]
            files = [m for m in accepted if not m.is_dir()]
            tops = {PurePosixPath(m.filename).parts[0] for m in files}
            wrapped = files and all(len(PurePosixPath(m.filename).parts) == 2 for m in files) and len(tops) == 1
            total = 0
            for member in files:
                parts = PurePosixPath(member.filename).parts
                if len(parts) != 1 and not wrapped:
                    submission.problems.append(Problem(member.filename, "ignored: files must be at the top of the submission (or in one folder)"))
                    continue
                if parts[-1] in submission.files:
                    submission.problems.append(Problem(member.filename, "ignored: a second member of the same name (the first is graded)"))
                    continue
                data, reason = _inflate(archive, member, total)
                if reason:
                    submission.problems.append(Problem(member.filename, reason))
                    continue
                total += len(data)
                submission.files[parts[-1]] = data
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        submission.error = f"not a readable zip file: {exc}"


def _metadata(name: str) -> bool:
    """What archivers add on their own (macOS's ``__MACOSX/`` and ``._`` files, ``.DS_Store``): skipped silently."""
    parts = PurePosixPath(name).parts
    return bool(parts) and (parts[0] == "__MACOSX" or parts[-1] == ".DS_Store" or parts[-1].startswith("._"))


def _zip_member_ok(member: zipfile.ZipInfo, submission: Submission) -> bool:
    name = member.filename
    unix_mode = member.external_attr >> 16
    if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name) or "\\" in name:
        reason = "refused: an absolute name (zip members must be plain relative names)"
    elif any(part == ".." for part in PurePosixPath(name).parts):
        reason = "refused: a name with '..' (zip members may not point outside the submission)"
    elif stat.S_ISLNK(unix_mode):
        reason = "refused: a symbolic link (links are never followed; hand in the file itself)"
    elif member.flag_bits & 0x1:
        reason = "refused: an encrypted member"
    elif "\x00" in name:
        reason = "refused: a name with a NUL character"
    else:
        return True
    submission.problems.append(Problem(name, reason))
    return False


def _inflate(archive: zipfile.ZipFile, member: zipfile.ZipInfo, total: int) -> tuple[bytes | None, str | None]:
    """A member's bytes, read in chunks and stopped at the limits whatever its header declares."""
    limit = min(MAX_FILE_BYTES, MAX_TOTAL_BYTES - total)
    chunks, size = [], 0
    try:
        with archive.open(member) as stream:
            while True:
                chunk = stream.read(1024 * 1024)
                if not chunk:
                    break
                size += len(chunk)
                if size > limit:
                    which = "per file" if limit == MAX_FILE_BYTES else "in all"
                    cap = MAX_FILE_BYTES if limit == MAX_FILE_BYTES else MAX_TOTAL_BYTES
                    return None, f"refused: inflates past the limit of {cap // (1024 * 1024)} MiB {which} (a zip bomb?)"
                if size > RATIO_FLOOR and size > MAX_RATIO * max(member.compress_size, 1):
                    return None, f"refused: compressed more than {MAX_RATIO} to 1 (a zip bomb?)"
                chunks.append(chunk)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError, RuntimeError) as exc:
        return None, f"cannot inflate: {exc}"
    return b"".join(chunks), None


# --------------------------------------------------------------------------- one case's files


def tree_name(case: str, probe: tuple[int, int]) -> str:
    """The file name of the snapshot of ``probe`` ``(x, y)`` of ``case``: ``<case>.px<X>_<Y>.tree.json``."""
    return f"{case}.px{probe[0]}_{probe[1]}.tree.json"


def case_image(submission: Submission, case: str):
    """``(DecodedImage or None, problems)`` for ``<case>.png`` or ``<case>.exr``; PNG first when both are there."""
    from .image_files import ImageFileError, decode_image

    problems: list[Problem] = []
    found = []
    for suffix in IMAGE_SUFFIXES:
        data, note = submission.lookup(case + suffix)
        if note:
            problems.append(Problem(case + suffix, note))
        if data is not None:
            found.append((suffix, data))
    if not found:
        if not any(p.reason.startswith("refused") for p in problems):
            problems.append(Problem(f"{case}.png", "missing: no image for this case (no image credit)"))
        return None, problems
    if len(found) > 1:
        problems.append(Problem(f"{case}.exr", f"ignored: {case}.png is graded when both are handed in"))
    suffix, data = found[0]
    try:
        return decode_image(data, suffix), problems
    except ImageFileError as exc:
        problems.append(Problem(case + suffix, f"{exc} (no image credit)"))
        return None, problems


def case_tree(submission: Submission, case: str, probe: tuple[int, int]):
    """``(snapshot dict or None, problems)`` for the tree of ``probe``, validated by the shared snapshot reader.

    The snapshot reader (:mod:`whitted.core.trace_format`) bounds the size, the
    nesting and the numbers and checks the schema; a snapshot of another format
    version is named as such.
    """
    from whitted.core import trace_format

    name = tree_name(case, probe)
    data, note = submission.lookup(name)
    problems = [Problem(name, note)] if note else []
    if data is None:
        if not note:
            problems.append(Problem(name, "missing: no ray tree for this probe pixel (no tree credit for it)"))
        return None, problems
    if not data.strip():
        problems.append(Problem(name, "empty file (no tree credit for it)"))
        return None, problems
    if len(data) > trace_format.MAX_BYTES:
        problems.append(Problem(name, f"refused: larger than the snapshot limit of {trace_format.MAX_BYTES} bytes"))
        return None, problems
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        problems.append(Problem(name, f"not UTF-8 text ({exc.reason} at byte {exc.start}) (no tree credit for it)"))
        return None, problems
    try:
        document = trace_format.loads(text, name)
    except trace_format.TraceFormatError as exc:
        problems.append(Problem(name, _snapshot_reason(text, exc, trace_format)))
        return None, problems
    except RecursionError:
        problems.append(Problem(name, "nested too deeply to read (no tree credit for it)"))
        return None, problems
    return document, problems


def _snapshot_reason(text: str, exc, trace_format) -> str:
    """The snapshot reader's first problems in one line; a format version other than the grader's said first."""
    version = re.search(r'"version"\s*:\s*(-?\d+)', text[:4096])
    if version and int(version.group(1)) != trace_format.VERSION:
        return f"a snapshot of format version {version.group(1)}; the grader reads version {trace_format.VERSION} (no tree credit for it)"
    shown = "; ".join(exc.problems[:3]) + (f"; and {len(exc.problems) - 3} more" if len(exc.problems) > 3 else "")
    return f"not a valid ray-tree snapshot: {shown} (no tree credit for it)"


def extra_files(submission: Submission, expected: set[str]) -> list[Problem]:
    """A line for each file that is no case's image or tree (ignored, never read further)."""
    lowered = {name.lower() for name in expected}
    return [
        Problem(name, "ignored: not an image or tree of any case of this assignment")
        for name in sorted(submission.files)
        if name.lower() not in lowered
    ]
