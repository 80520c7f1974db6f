"""The map file: Parquet with two SHA-256 hashes (its bytes and its content), checked on
read, replaced atomically (docs/braking_map.md)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import secrets
from pathlib import Path
from typing import Optional

from ..errors import CorruptMapError
from ..planner import METHODS
from .boxes import SYMMETRIC_METHODS
from .columns import column_names, column_type
from .recipe import LIMIT_FIELDS
from .sampling import SAMPLINGS

FORMAT = "modalbrake-braking-map"
FORMAT_VERSION = 2
# Keys of the Parquet footer's key-value metadata.
_INFO_KEY = b"modalbrake"
_CONTENT_HASH_KEY = b"modalbrake_content_sha256"
_FILE_HASH_KEY = b"modalbrake_file_sha256"
_UNSET_FILE_HASH = b"0" * 64  # the file hash's digits while the file's own SHA-256 is taken
_HEX_SHA256 = re.compile(rb"[0-9a-f]{64}")


def table(rows: list[dict], names: list[str]):
    """The Arrow table of the map's ``rows``, its columns ``names`` in file order."""
    import pyarrow as pa

    return pa.table({name: pa.array([row[name] for row in rows], pa.type_for_alias(column_type(name)))
                     for name in names})


def info_json(info: dict) -> bytes:
    """The metadata as the file stores and hashes it."""
    return json.dumps(info, sort_keys=True).encode()


def write_map(path, table, info: dict) -> None:
    """Writes ``table`` and ``info`` as a map file, atomically."""
    _write_atomically(Path(path), file_bytes(table, info_json(info)))


def read_map(path) -> tuple:
    """(table without footer metadata, info) of a map file whose hashes, metadata and
    columns check out; else :class:`CorruptMapError` naming what does not."""
    table, metadata = _read_verified(path)
    info_bytes = metadata.get(_INFO_KEY)
    if info_bytes is None:
        raise CorruptMapError(f"{path} is not a braking map: no {_INFO_KEY.decode()!r} metadata", field="metadata")
    try:
        info = json.loads(info_bytes)
    except ValueError as error:  # not UTF-8, or not JSON
        raise CorruptMapError(f"{path}: metadata is not JSON: {error}", field="metadata") from error
    _check_info(info, path)
    _check_schema(table, info, path)
    recorded = metadata.get(_CONTENT_HASH_KEY, b"").decode(errors="replace")
    if content_sha256(table, info_bytes) != recorded:
        raise CorruptMapError(f"{path}: its columns and metadata differ from the content SHA-256 it records",
                              field="content_sha256")
    return table.replace_schema_metadata(None), info


def content_sha256(table, info_json: bytes) -> str:
    """SHA-256 (hex) of what defines a map, whatever Parquet encoding stores it.

    Hashed in this order, each part preceded by its length in bytes (8 bytes,
    little-endian): the metadata JSON (UTF-8, as stored); then the row count (8 bytes,
    little-endian); then per column in file order its name, its Arrow type (``double``,
    ``int64`` or ``string``) and its values: the 8-byte little-endian numbers of the
    column as one part, or each string's UTF-8 bytes as one part.
    """
    import pyarrow as pa

    digest = hashlib.sha256()

    def part(data: bytes) -> None:
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)

    part(info_json)
    digest.update(table.num_rows.to_bytes(8, "little"))
    for name, column in zip(table.column_names, table.columns):
        part(name.encode())
        part(str(column.type).encode())
        if pa.types.is_string(column.type):
            for value in column.to_pylist():
                part(value.encode())
        else:
            values = column.to_numpy()
            part(values.astype(values.dtype.newbyteorder("<"), copy=False).tobytes())
    return digest.hexdigest()


def file_bytes(table, info_json: bytes, content_hash: Optional[str] = None) -> bytes:
    """The map file: Parquet whose footer metadata holds ``info_json``, the content hash
    (default: that of ``table`` and ``info_json``) and the file's own SHA-256."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    content_hash = content_sha256(table, info_json) if content_hash is None else content_hash
    metadata = {_INFO_KEY: info_json, _CONTENT_HASH_KEY: content_hash.encode(), _FILE_HASH_KEY: _UNSET_FILE_HASH}
    sink = pa.BufferOutputStream()
    # The key occurs once in the bytes: the footer's other copy of the metadata (ARROW:schema) is base64.
    pq.write_table(table.replace_schema_metadata(metadata), sink)
    data = bytearray(sink.getvalue().to_pybytes())
    digits = _file_hash_digits(data)
    data[digits] = hashlib.sha256(data).hexdigest().encode()
    return bytes(data)


def _file_hash_digits(data) -> Optional[slice]:
    """Where the file hash is: the first 64 hex digits within 8 bytes after the last
    occurrence of its key (the footer's key-value metadata); None if there are none."""
    key = data.rfind(_FILE_HASH_KEY)
    if key < 0:
        return None
    start = key + len(_FILE_HASH_KEY)
    match = _HEX_SHA256.search(data, start, start + 8 + 64)
    return None if match is None or match.start() >= start + 8 else slice(*match.span())


def _read_verified(path) -> tuple:
    """(table, footer metadata) of a map file whose bytes match their recorded SHA-256.

    The check comes first, so Parquet parses only bytes exactly as :meth:`BrakingMap.save`
    wrote them: a flipped bit anywhere in the file is refused before anything is read.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = Path(path).read_bytes()
    digits = _file_hash_digits(data)
    if digits is None:
        raise CorruptMapError(f"{path} is not a braking map, or is damaged: it records no "
                              f"{_FILE_HASH_KEY.decode()} (the SHA-256 of the file)", field="file_sha256")
    recorded = data[digits].decode()
    actual = hashlib.sha256(data[:digits.start] + _UNSET_FILE_HASH + data[digits.stop:]).hexdigest()
    if actual != recorded:
        raise CorruptMapError(f"{path} is damaged: its SHA-256 {actual[:16]}... differs from the "
                              f"{recorded[:16]}... it records", field="file_sha256")
    try:
        parquet = pq.ParquetFile(pa.BufferReader(data))
        return parquet.read(), parquet.metadata.metadata or {}
    except Exception as error:  # whatever pyarrow raises on bytes that are not Parquet
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise CorruptMapError(f"{path} is not readable Parquet: {reason}", field="file") from error


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_str(value) -> bool:
    return isinstance(value, str)


def _is_list(value, item, length: Optional[int] = None) -> bool:
    return isinstance(value, list) and all(map(item, value)) and (length is None or len(value) == length)


def _optional(check):
    return lambda value: value is None or check(value)


def _check_entries(entries, rules: dict, prefix: str, path) -> None:
    """Refuses the first entry that is missing or breaks its rule (``rules``: name ->
    (check, what it must be)), naming it ``prefix + name``."""
    for name, (check, expected) in rules.items():
        field = prefix + name
        if name not in entries:
            raise CorruptMapError(f"{path}: metadata has no {field}", field=field)
        if not check(entries[name]):
            shown = json.dumps(entries[name])
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise CorruptMapError(f"{path}: metadata {field} = {shown} must be {expected}", field=field)


def _check_info(info, path) -> None:
    """Refuses metadata that is not a map's (:class:`CorruptMapError` naming the entry)."""
    if not isinstance(info, dict):
        raise CorruptMapError(f"{path}: metadata is not a JSON object", field="metadata")
    _check_entries(info, {
        "format": (lambda v: v == FORMAT, repr(FORMAT)),
        "format_version": (lambda v: v == FORMAT_VERSION, f"{FORMAT_VERSION} (this modalbrake's format)"),
        "moving_joints": (lambda v: _is_list(v, _is_int) and 0 < len(v) == len(set(v)),
                          "a non-empty list of distinct joint numbers"),
        "methods": (lambda v: _is_list(v, lambda m: m in METHODS) and 0 < len(v) == len(set(v)),
                    f"a non-empty list of distinct methods of {list(METHODS)}"),
    }, "", path)
    n = len(info["moving_joints"])
    numbers = (lambda v: _is_list(v, _is_number, n), f"a list of {n} finite numbers")
    _check_entries(info, {
        "modalbrake_version": (_is_str, "a string"),
        "robot": (lambda v: isinstance(v, dict), "an object (how to rebuild the robot)"),
        "robot_name": (_is_str, "a string"),
        "joint_names": (lambda v: _is_list(v, _is_str), "a list of strings"),
        "locked_configuration": (lambda v: _is_list(v, _is_number), "a list of finite numbers [rad]"),
        "ee_frame": (_is_str, "a string"),
        "limits": (lambda v: isinstance(v, dict), "an object of the limit fields"),
        "speed": (lambda v: _is_number(v) and 0 < v <= 1, "a number in (0, 1]"),
        "dq_vertex": numbers,
        "dt": (lambda v: _is_number(v) and v > 0, "a number > 0 [s]"),
        "sampling": (lambda v: v in SAMPLINGS + ("given",), f"one of {list(SAMPLINGS + ('given',))}"),
        "samples": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
        "seed": (_is_int, "an integer"),
        "grid_shape": (_optional(lambda v: _is_list(v, _is_int, n)), f"null or a list of {n} integers"),
        "limit_methods": (lambda v: v == list(SYMMETRIC_METHODS), str(list(SYMMETRIC_METHODS))),
        "worst_case": (_is_str, "a string"),
        "limit_states": (_is_str, "a string"),
        "units": (lambda v: isinstance(v, dict) and _is_list(list(v.values()), _is_str), "an object of unit names"),
    }, "", path)
    _check_entries(info["limits"], {f: numbers for f in LIMIT_FIELDS}, "limits.", path)
    robot = info["robot"]
    _check_entries(robot, {
        "kind": (lambda v: v in ("panda", "urdf"), "'panda' or 'urdf'"),
        "moving_joints": (_optional(lambda v: _is_list(v, _is_int)), "null or a list of joint numbers"),
        "locked_configuration": (_optional(lambda v: _is_list(v, _is_number)), "null or a list of finite numbers"),
        "urdf": (lambda v: _is_str(v) if robot.get("kind") == "urdf" else v is None,
                 "the URDF path of a 'urdf' robot, else null"),
        "limits": (lambda v: (isinstance(v, dict) and all(_is_list(v.get(f), _is_number) for f in LIMIT_FIELDS)
                              if robot.get("kind") == "urdf" else v is None),
                   f"an object of {list(LIMIT_FIELDS)} for a 'urdf' robot, else null"),
        "ee_frame": (_optional(_is_str), "null or a frame name"),
        "name": (_optional(_is_str), "null or a string"),
        "payload": (_optional(lambda v: isinstance(v, list) and len(v) == 3 and _is_number(v[0])
                              and _is_list(v[1], _is_number, 3) and _is_list(v[2], _is_number, 9)),
                    "null or [mass, com (3), inertia (9)]"),
    }, "robot.", path)


def _check_schema(table, info: dict, path) -> None:
    """Refuses columns other than the metadata's map has (names in order, types, no nulls) and a
    row count other than ``samples`` (:class:`CorruptMapError` naming the column)."""
    expected = column_names(info["moving_joints"], info["methods"])
    names = table.column_names
    if names != expected:
        i = next((i for i, (a, b) in enumerate(zip(names, expected)) if a != b), min(len(names), len(expected)))
        got, want = (names[i] if i < len(names) else None), (expected[i] if i < len(expected) else None)
        raise CorruptMapError(f"{path}: column {i} is {got!r}, expected {want!r} (the columns of the metadata's "
                              f"moving_joints and methods)", field=want or got)
    for name, column in zip(names, table.columns):
        if str(column.type) != column_type(name):
            raise CorruptMapError(f"{path}: column {name!r} has type {column.type}, expected {column_type(name)}",
                                  field=name)
        if column.null_count:
            raise CorruptMapError(f"{path}: column {name!r} has {column.null_count} missing values", field=name)
    if table.num_rows != info["samples"]:
        raise CorruptMapError(f"{path}: {table.num_rows} rows, but the metadata says samples = {info['samples']}",
                              field="samples")


def _write_atomically(path: Path, data: bytes) -> None:
    """Writes ``data`` as ``path`` all at once: a reader sees the old file or the new one,
    never part of either, whatever happens to this process or other writers meanwhile.

    The bytes go to a new temporary file in the same directory (same file system, so the
    rename is atomic), are flushed to disk, and then replace ``path``.
    """
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(8)}.tmp")
    fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies, as for open()
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    if hasattr(os, "O_DIRECTORY"):  # the rename itself survives a power loss once the directory is synced
        directory = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)


# ---------------------------------------------------------------------------------------
