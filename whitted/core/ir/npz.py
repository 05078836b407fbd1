"""Reading and writing IR files: one ``.npz`` of the declared columns and a JSON ``meta``, read as untrusted data."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from ..files import atomic_path
from .columns import Column, MetaValue, columns_of, declarations, shape_text
from .scene import SceneIR
from .settings import Settings
from .tables import TABLES
from .validation import validate
from .vocabulary import IR_VERSION, IRError


def save(scene: SceneIR, path: str | os.PathLike) -> Path:
    """Write ``scene`` to ``path`` (``.npz``) atomically; return the path.

    Each present table's columns become arrays named ``table.column``; its
    metadata values go into the JSON array ``meta`` at their declared paths.
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise IRError(f"{path}: an IR file must end in .npz")
    validate(scene)
    meta = {
        "format": "whitted-scene-ir",
        "version": scene.version,
        "settings": dataclasses.asdict(scene.settings),
        "prim_paths": list(scene.prim_paths),
        "source": scene.source,
        "warnings": list(scene.warnings),
        "features": list(scene.features),
    }
    arrays: dict[str, np.ndarray] = {}
    for name in TABLES:
        table = getattr(scene, name)
        if table is None:
            continue
        for field_name, spec in declarations(table).items():
            value = getattr(table, field_name)
            if isinstance(spec, Column):
                arrays[f"{name}.{field_name}"] = np.asarray(value)
            else:
                *parents, key = spec.path
                node = meta
                for parent in parents:
                    node = node.setdefault(parent, {})
                node[key] = list(value) if spec.rows is not None else value
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
    return path


MAX_IR_FILE_BYTES = 2 * 1024**3
"""The largest IR file ``load`` opens (bytes on disk)."""
MAX_IR_ARRAY_BYTES = 1024**3
"""The most bytes all of an IR file's arrays may declare together (four 4096-square textures fit)."""
MAX_IR_META_CHARS = 16 * 1024**2
"""The longest ``meta`` JSON text ``load`` parses (characters)."""
MAX_IR_META_DEPTH = 64
"""The deepest nesting of ``meta``'s JSON arrays and objects (whitted writes 3 levels)."""
MAX_IR_MEMBERS = 256
"""The most arrays an IR file may hold."""


def load(path: str | os.PathLike) -> SceneIR:
    """Read and validate an IR file written by :func:`save`. Never unpickles.

    Nothing is inflated before it is checked: the file must be a regular file
    (a FIFO or a device is refused, never opened) of at most
    :data:`MAX_IR_FILE_BYTES`; every member's ``.npy`` header is read first,
    and its dtype and shape must be the declared column's, the columns of a
    row group must agree on their row count, and all arrays together must
    declare at most :data:`MAX_IR_ARRAY_BYTES`. The ``meta`` JSON is bounded
    in length and nesting. A damaged file (empty, truncated, a flipped byte)
    is an :class:`IRError`, never another exception.
    """
    import zipfile
    import zlib

    from ..files import not_a_file

    path = Path(path)
    problem = not_a_file(path)
    if problem == "no such file":
        raise IRError(f"{path}: no such file")
    if problem is not None:
        raise IRError(f"{path}: {problem}")
    size = path.stat().st_size
    if size > MAX_IR_FILE_BYTES:
        raise IRError(f"{path}: {size} bytes is more than an IR file may have ({MAX_IR_FILE_BYTES})")
    try:
        with zipfile.ZipFile(path) as archive:
            headers = _member_headers(path, archive)
            _check_declared_sizes(path, headers)
            arrays = {key: _read_member(archive, member) for key, (member, _, _) in headers.items()}
    except IRError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError) as exc:
        # (zipfile raises RuntimeError for a member whose flags say "encrypted", as one flipped bit can)
        raise IRError(f"{path}: not a whitted IR file, or a damaged one ({type(exc).__name__}: {exc})") from None
    meta = _parse_meta(path, arrays.pop("meta", None))
    if not isinstance(meta, dict) or meta.get("format") != "whitted-scene-ir":
        raise IRError(f"{path}: not a whitted IR file")
    if meta.get("version") != IR_VERSION:
        raise IRError(
            f"{path}: IR version {meta.get('version')} is not supported (this whitted reads version {IR_VERSION}); "
            "compile the scene again"
        )
    try:
        return _build_loaded(path, arrays, meta)
    except IRError:
        raise
    except (TypeError, AttributeError, KeyError, ValueError, ZeroDivisionError, RecursionError) as exc:
        raise IRError(f"{path}: not a valid whitted IR file ({type(exc).__name__}: {exc})") from None


def _member_headers(path: Path, archive) -> dict[str, tuple[str, tuple, np.dtype]]:
    """Each array's name -> (zip member, declared shape, dtype), from the ``.npy`` headers alone."""
    names = archive.namelist()
    if len(names) > MAX_IR_MEMBERS:
        raise IRError(f"{path}: {len(names)} arrays is more than an IR file may hold ({MAX_IR_MEMBERS})")
    headers = {}
    for member in names:
        if not member.endswith(".npy"):
            raise IRError(f"{path}: not a whitted IR file (member {member!r} is not an array)")
        with archive.open(member) as stream:
            version = np.lib.format.read_magic(stream)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
            else:
                raise IRError(f"{path}: array {member!r} has .npy format version {version}, which is not read")
        if dtype.hasobject:
            raise IRError(f"{path}: array {member!r} holds Python objects; IR arrays never do")
        headers[member[: -len(".npy")]] = (member, tuple(shape), dtype)
    return headers


def _check_declared_sizes(path: Path, headers: dict[str, tuple[str, tuple, np.dtype]]) -> None:
    """Refuse declared shapes that are not the columns', disagree within a row group, or exceed the limit."""
    total = 0
    rows: dict[tuple[str, str], dict[str, int]] = {}
    for key, (_, shape, dtype) in headers.items():
        count = int(np.prod(shape, dtype=object)) if shape else 1
        total += count * dtype.itemsize
        if total > MAX_IR_ARRAY_BYTES:
            raise IRError(f"{path}: the arrays declare more than {MAX_IR_ARRAY_BYTES} bytes (the limit of an IR file)")
        if key == "meta":
            if shape != () or dtype.kind != "U" or dtype.itemsize // 4 > MAX_IR_META_CHARS:
                raise IRError(f"{path}: the metadata must be one text of at most {MAX_IR_META_CHARS} characters")
            continue
        table, _, field_name = key.partition(".")
        spec = declarations(TABLES[table]).get(field_name) if table in TABLES else None
        if not isinstance(spec, Column):
            continue  # reported with the table's other columns, by _build_loaded
        if dtype != spec.dtype:
            raise IRError(f"{path}: {key}: expected dtype {spec.dtype}, got {dtype}")
        fixed = tuple(None if isinstance(n, str) else n for n in spec.shape)
        if len(shape) != len(fixed) or any(want not in (None, got) for want, got in zip(fixed, shape)):
            raise IRError(f"{path}: {key}: expected shape {shape_text(spec.shape)}, got {shape}")
        if spec.rows is not None:
            rows.setdefault((table, spec.rows), {})[field_name] = shape[0]
    for (table, symbol), by_field in rows.items():
        if len(set(by_field.values())) > 1:
            listed = ", ".join(f"{field} {n}" for field, n in by_field.items())
            raise IRError(f"{path}: {table}: the fields with {symbol} rows have different lengths ({listed})")


def _read_member(archive, member: str) -> np.ndarray:
    """One array whose header has been checked; reads no more than it declares, plus one byte.

    That byte must be the member's end: then the zip's CRC is checked (a
    flipped byte anywhere in the data is caught), and a member holding more
    than its header declares is refused rather than inflated.
    """
    with archive.open(member) as stream:
        array = np.lib.format.read_array(stream, allow_pickle=False)
        if stream.read(1):
            raise IRError(f"array {member!r} holds more data than its header declares")
    return array


def _parse_meta(path: Path, text_array) -> object:
    """The ``meta`` JSON, refused before parsing if it nests deeper than :data:`MAX_IR_META_DEPTH`."""
    if text_array is None:
        raise IRError(f"{path}: not a whitted IR file (no metadata)")
    text = str(text_array)
    if _json_depth(text) > MAX_IR_META_DEPTH:
        raise IRError(f"{path}: the metadata nests deeper than {MAX_IR_META_DEPTH} levels")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise IRError(f"{path}: not a whitted IR file (the metadata is not JSON)") from None


def _json_depth(text: str) -> int:
    """The deepest bracket nesting of JSON ``text``, brackets inside strings not counted (linear time)."""
    import re

    # Strings (with their escapes) drop out first; what is left are the structural brackets.
    structure = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)
    steps = np.frombuffer(structure.encode("ascii", "replace"), dtype=np.uint8)
    change = (np.isin(steps, (ord("["), ord("{")))).astype(np.int64) - np.isin(steps, (ord("]"), ord("}")))
    return int(np.cumsum(change).max(initial=0))


def _build_loaded(path: Path, arrays: dict, meta: dict) -> SceneIR:
    tables: dict[str, object] = {}
    for name, table_class in TABLES.items():
        prefix = name + "."
        stored = {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)}
        if not stored:
            tables[name] = None
            continue
        columns = columns_of(table_class)
        missing, unknown = set(columns) - set(stored), set(stored) - set(columns)
        if missing:
            raise IRError(f"{path}: table {name} lacks {', '.join(sorted(missing))}")
        if unknown:
            raise IRError(f"{path}: table {name} has unknown columns {', '.join(sorted(unknown))}")
        values: dict[str, object] = dict(stored)
        for field in dataclasses.fields(table_class):
            spec = field.metadata["ir"]
            if isinstance(spec, MetaValue):
                values[field.name] = _read_meta_value(path, meta, spec, field.default)
        tables[name] = table_class(**values)
    settings = meta["settings"]
    settings["background"] = tuple(settings["background"])
    settings["ambient"] = tuple(settings["ambient"])
    scene = SceneIR(
        settings=Settings(**settings),
        prim_paths=tuple(meta["prim_paths"]),
        source=meta["source"],
        warnings=tuple(meta["warnings"]),
        version=meta["version"],
        **tables,
    )
    try:
        return validate(scene)
    except IRError as exc:
        raise IRError(f"{path}: {exc}") from None


def _read_meta_value(path: Path, meta: dict, spec: MetaValue, default):
    node = meta
    for key in spec.path:
        if not isinstance(node, dict) or key not in node:
            if default is dataclasses.MISSING:
                raise IRError(f"{path}: the metadata lacks {'.'.join(spec.path)}")
            return default
        node = node[key]
    if spec.rows is not None:
        if not isinstance(node, list):
            raise IRError(f"{path}: metadata {'.'.join(spec.path)} must be a list")
        return tuple(node)
    return node
