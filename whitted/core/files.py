"""Atomic file writes (a file appears complete or not at all) and what a path that is not a file is."""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from pathlib import Path

PNG_TRAILER = b"\x00\x00\x00\x00IEND\xaeB`\x82"
"""The last 12 bytes of every complete PNG file: the empty IEND chunk with its CRC."""


class IncompleteWrite(OSError):
    """A write that did not reach the disk whole (full disk, quota); the old file, if any, is kept."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def not_a_file(path: str | os.PathLike) -> str | None:
    """What ``path`` is when it is not a regular file ("a directory", "a FIFO (named pipe)", ...); ``None`` for a file.

    A missing path is "no such file". Readers call this before opening, so that
    a FIFO never blocks them and ``/dev/zero`` is never read without end.
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if stat.S_ISREG(mode):
        return None
    kinds = (
        (stat.S_ISDIR, "a directory, not a file"),
        (stat.S_ISFIFO, "a FIFO (named pipe), not a file"),
        (stat.S_ISCHR, "a character device, not a file"),
        (stat.S_ISBLK, "a block device, not a file"),
        (stat.S_ISSOCK, "a socket, not a file"),
    )
    return next((text for test, text in kinds if test(mode)), "not a regular file")


def _check_complete(tmp: Path) -> None:
    """Raise :class:`IncompleteWrite` unless the finished temporary file is whole on disk.

    Some writers (libpng under OpenImageIO) ignore failed writes and report
    success, so the file is flushed and synced here (which raises on a full
    disk), a PNG must end in its IEND chunk, and a filesystem left with no
    free block means the writer may have been cut short.
    """
    with open(tmp, "rb+") as handle:
        os.fsync(handle.fileno())
        size = os.fstat(handle.fileno()).st_size
        if tmp.suffix.lower() == ".png":
            handle.seek(max(size - len(PNG_TRAILER), 0))
            if handle.read() != PNG_TRAILER:
                raise IncompleteWrite(errno.ENOSPC, "the image was cut short (is the disk full?)")
        space = os.fstatvfs(handle.fileno())
    free_blocks = space.f_bfree if os.geteuid() == 0 else space.f_bavail
    if space.f_blocks and free_blocks == 0:
        raise IncompleteWrite(errno.ENOSPC, os.strerror(errno.ENOSPC))


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The temporary name keeps the suffix (writers such as OpenImageIO pick the
    format from it). Before the rename the file is synced and checked to be
    whole (see :func:`_check_complete`); on any failure the temporary file is
    removed and an existing ``path`` is left as it was. Errors name ``path``,
    never the temporary file. The final file gets the usual permissions (0666
    less the umask), not the private mode of a temporary file.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory; give a file name", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise type(exc)(exc.errno or errno.EIO, f"cannot create a file here ({exc.strerror or exc})", str(path)) from None
    os.close(fd)
    try:
        try:
            yield Path(tmp)
            _check_complete(Path(tmp))
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
        except OSError as exc:
            nameless = exc.filename is None and exc.errno is not None  # e.g. ENOSPC from a write
            if nameless or exc.filename == tmp or tmp in str(exc):
                text = (exc.strerror or str(exc)).replace(tmp, str(path))
                raise type(exc)(exc.errno or errno.EIO, text, str(path)) from None
            raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes_atomically(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through :func:`atomic_path`: the file is the new bytes or the old ones."""
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def read_versioned_json(path: str | os.PathLike, *, format: str, version: int, names: tuple[str, str, str],
                        error: type[Exception]) -> dict:
    """A JSON object file whose ``format`` and ``version`` keys must be ``format`` and ``version``.

    ``names`` words the messages: what is read ("the golden manifest"), what
    the file is not ("a golden manifest") and what has a version ("golden
    manifest"). Every problem raises ``error`` with the path and the problem.
    """
    import json

    reading, kind, versioned = names
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise error(f"{path}: cannot read {reading}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise error(f"{path}: not JSON: {exc}") from None
    if not isinstance(document, dict) or document.get("format") != format:
        raise error(f"{path}: not {kind} (format must be {format!r})")
    if document.get("version") != version:
        raise error(f"{path}: {versioned} version {document.get('version')!r}; this whitted reads version {version}")
    return document


def section_markers(name: str) -> tuple[str, str]:
    """The two comment lines that enclose the generated section ``name`` of a Markdown page."""
    return f"<!-- generated section {name}: begin -->", f"<!-- generated section {name}: end -->"


def write_section(path: str | os.PathLike, name: str, markdown: str, *, title: str | None = None) -> None:
    """Replace the generated section ``name`` of the Markdown page ``path`` with ``markdown``, atomically.

    Several generators share one page (``docs/performance.md`` has a section
    per benchmark): each owns the text between its two markers
    (:func:`section_markers`) and leaves the rest of the page as it was. A
    section not yet on the page is appended; a page that does not exist is
    created, headed ``# title`` when ``title`` is given.
    """
    path = Path(path)
    begin, end = section_markers(name)
    block = f"{begin}\n{markdown.strip()}\n{end}"
    old = path.read_text(encoding="utf-8") if path.exists() else (f"# {title}\n" if title else "")
    start, stop = old.find(begin), old.find(end)
    if start >= 0 and stop > start:
        new = old[:start] + block + old[stop + len(end):]
    elif start >= 0 or stop >= 0:
        raise ValueError(f"{path}: the markers of section {name!r} are broken (one missing, or end before begin)")
    else:
        new = old.rstrip("\n") + ("\n\n" if old.strip() else "") + block + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(new, encoding="utf-8")
