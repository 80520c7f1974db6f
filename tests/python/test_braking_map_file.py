"""The braking map's file: every damaged or malformed file is refused, and saves are atomic."""

import hashlib
import json
import os
import threading
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import modalbrake as mb
from modalbrake import map as bm
from modalbrake.errors import CorruptMapError

SPEC = bm.RobotRecipe.panda([1, 2, 4])


@pytest.fixture(scope="module")
def small_map():
    # 3 Halton samples, one method: a file of a few kB, so that every bit of it can be flipped.
    return bm.build_map(SPEC, samples=3, dt=0.05, methods=["orthant"], workers=1, progress=False)


@pytest.fixture(scope="module")
def smaller_map(small_map):
    # The 2-sample Halton map: the first 2 rows of the 3-sample one (the same Halton points).
    return mb.BrakingMap(small_map.table.slice(0, 2), {**small_map.info, "samples": 2}, small_map.robot)


def _info_json(m) -> bytes:
    return json.dumps(m.info, sort_keys=True).encode()


def _write(path: Path, table, info_json: bytes, content_hash=None) -> Path:
    """A file with a right file hash around whatever table and metadata the test gives."""
    path.write_bytes(bm.file.file_bytes(table, info_json, content_hash))
    return path


def _refusal(path) -> CorruptMapError:
    with pytest.raises(CorruptMapError) as info:
        mb.BrakingMap.load(path)
    assert "\n" not in str(info.value)
    return info.value


def test_saved_map_loads_with_its_content_hash(small_map, tmp_path):
    path = tmp_path / "map.parquet"
    small_map.save(path)
    loaded = mb.BrakingMap.load(path)
    assert loaded.table.equals(small_map.table) and loaded.info == json.loads(_info_json(small_map))
    assert loaded.content_sha256 == small_map.content_sha256
    footer = pq.ParquetFile(path).metadata.metadata
    assert footer[b"modalbrake_content_sha256"].decode() == small_map.content_sha256
    # The recorded file hash is the SHA-256 of the file with its own digits read as zeros.
    digits = footer[b"modalbrake_file_sha256"]
    data = path.read_bytes()
    assert data.count(digits) == 1
    assert hashlib.sha256(data.replace(digits, b"0" * 64)).hexdigest().encode() == digits


def test_content_hash_covers_every_value_and_the_metadata(small_map, smaller_map):
    table = small_map.table
    column = table.column_names.index("orthant_stopping_time")
    values = table.column(column).to_numpy().copy()
    values[1] = np.nextafter(values[1], np.inf)  # one ulp
    nudged = table.set_column(column, "orthant_stopping_time", pa.array(values))
    info_json = _info_json(small_map)
    assert bm.content_sha256(nudged, info_json) != small_map.content_sha256
    assert bm.content_sha256(table, info_json.replace(b'"dt": 0.05', b'"dt": 0.06')) != small_map.content_sha256
    assert smaller_map.content_sha256 != small_map.content_sha256


def test_every_flipped_bit_is_refused_on_load(small_map, tmp_path):
    path = tmp_path / "map.parquet"
    small_map.save(path)
    size = path.stat().st_size
    accepted, foreign = [], []
    with open(path, "r+b") as f:
        for position in range(size):
            original = os.pread(f.fileno(), 1, position)[0]
            for bit in range(8):
                os.pwrite(f.fileno(), bytes([original ^ (1 << bit)]), position)
                try:
                    mb.BrakingMap.load(path)
                    accepted.append((position, bit))
                except CorruptMapError as error:
                    assert "\n" not in str(error)
                except Exception as error:  # anything but modalbrake's own error is a failure too
                    foreign.append((position, bit, type(error).__name__))
            os.pwrite(f.fileno(), bytes([original]), position)
    assert accepted == [] and foreign == []
    assert mb.BrakingMap.load(path).table.equals(small_map.table)  # every bit restored


def test_edited_metadata_or_data_is_refused(small_map, tmp_path):
    path = tmp_path / "map.parquet"
    small_map.save(path)
    # Edited with pyarrow, the hashes copied over: the file hash no longer matches.
    table = pq.read_table(path)
    metadata = dict(table.schema.metadata)
    metadata[b"modalbrake"] = metadata[b"modalbrake"].replace(b'"speed": 1.0', b'"speed": 0.5')
    pq.write_table(table.replace_schema_metadata(metadata), tmp_path / "edited.parquet")
    assert _refusal(tmp_path / "edited.parquet").field == "file_sha256"
    # Edited with a right file hash but the old content hash: the content hash no longer matches.
    edited = _info_json(small_map).replace(b'"speed": 1.0', b'"speed": 0.5')
    assert edited != _info_json(small_map)
    plain = small_map.table
    _write(tmp_path / "rehashed.parquet", plain, edited, small_map.content_sha256)
    assert _refusal(tmp_path / "rehashed.parquet").field == "content_sha256"
    column = plain.column_names.index("orthant_stopping_time")
    shorter = plain.set_column(column, "orthant_stopping_time", pa.array(plain.column(column).to_numpy() * 0.5))
    _write(tmp_path / "data.parquet", shorter, _info_json(small_map), small_map.content_sha256)
    assert _refusal(tmp_path / "data.parquet").field == "content_sha256"


def _edit(info: dict, path: str, value) -> dict:
    """A deep copy of ``info`` with the entry at the dotted ``path`` set to ``value`` (removed if KeyError)."""
    info = json.loads(json.dumps(info))
    *parents, name = path.split(".")
    target = info
    for parent in parents:
        target = target[parent]
    if value is KeyError:
        del target[name]
    else:
        target[name] = value
    return info


@pytest.mark.parametrize("entry, value, field", [
    ("speed", KeyError, "speed"),
    ("speed", "fast", "speed"),
    ("speed", 1.5, "speed"),
    ("dt", float("nan"), "dt"),
    ("format", "a-parquet-file", "format"),
    ("format_version", 1, "format_version"),
    ("moving_joints", [1, "2", 4], "moving_joints"),
    ("moving_joints", [], "moving_joints"),
    ("methods", ["fastest"], "methods"),
    ("methods", "orthant", "methods"),
    ("limits.dq_max", [2.175, 2.175], "limits.dq_max"),
    ("limits", KeyError, "limits"),
    ("limits.tau_max", None, "limits.tau_max"),
    ("samples", 7, "samples"),
    ("samples", True, "samples"),
    ("robot", "panda", "robot"),
    ("robot.kind", "abb", "robot.kind"),
    ("robot.kind", KeyError, "robot.kind"),
    ("robot.payload", [1.0], "robot.payload"),
    ("robot.moving_joints", {"1": 2}, "robot.moving_joints"),
    ("robot.urdf", "arm.urdf", "robot.urdf"),
    ("joint_names", ["a", 2], "joint_names"),
    ("grid_shape", [3], "grid_shape"),
])
def test_malformed_metadata_is_refused_naming_the_field(small_map, tmp_path, entry, value, field):
    info_json = json.dumps(_edit(small_map.info, entry, value), sort_keys=True).encode()
    path = _write(tmp_path / "map.parquet", small_map.table, info_json)  # both hashes right
    error = _refusal(path)
    assert error.field == field and field in str(error)


def test_metadata_that_is_not_a_json_object_is_refused(small_map, tmp_path):
    for raw in (b'{"format": ', b"[1, 2]", b"\xff\xfe"):
        assert _refusal(_write(tmp_path / "map.parquet", small_map.table, raw)).field == "metadata"


def test_columns_other_than_the_maps_are_refused_naming_the_column(small_map, tmp_path):
    table, info_json = small_map.table, _info_json(small_map)
    flags = table.column_names.index("orthant_flags")
    tables = {
        "orthant_flags": [table.remove_column(flags),
                          table.set_column(flags, "orthant_flags", table.column(flags).cast(pa.float64())),
                          table.set_column(flags, "orthant_flags", pa.array([1, None, 0], pa.int64()))],
        "q_j1": [table.rename_columns(["q_j7"] + table.column_names[1:])],
        "extra": [table.append_column("extra", pa.array([0.0, 0.0, 0.0]))],
    }
    for field, variants in tables.items():
        for variant in variants:
            assert _refusal(_write(tmp_path / "map.parquet", variant, info_json)).field == field


def test_a_file_with_a_right_hash_that_is_not_parquet_is_refused(tmp_path):

    data = bytearray(b"PAR1 not a footer modalbrake_file_sha256\x18\x40" + b"0" * 64 + b"PAR1")
    start = data.index(b"0" * 64)
    data[start:start + 64] = hashlib.sha256(data).hexdigest().encode()
    (tmp_path / "junk.parquet").write_bytes(bytes(data))
    error = _refusal(tmp_path / "junk.parquet")
    assert error.field == "file" and "not readable Parquet" in str(error)
    (tmp_path / "empty.parquet").write_bytes(b"")
    assert _refusal(tmp_path / "empty.parquet").field == "file_sha256"


def test_concurrent_saves_leave_one_writers_complete_map(small_map, smaller_map, tmp_path):
    path = tmp_path / "map.parquet"
    small_map.save(path)
    maps = (small_map, smaller_map)
    hashes = {m.content_sha256 for m in maps}
    done = threading.Event()
    read, failures = [], []

    def writer(m):
        for _ in range(25):
            m.save(path)

    def reader():
        while not done.is_set():
            try:
                read.append(mb.BrakingMap.load(path).content_sha256)
            except Exception as error:
                failures.append(repr(error))

    readers = [threading.Thread(target=reader) for _ in range(2)]
    writers = [threading.Thread(target=writer, args=(maps[i % 2],)) for i in range(4)]
    for t in readers + writers:
        t.start()
    for t in writers:
        t.join()
    done.set()
    for t in readers:
        t.join()
    assert failures == [] and read and set(read) <= hashes
    final = mb.BrakingMap.load(path)
    assert any(final.table.equals(m.table) and final.info == json.loads(_info_json(m)) for m in maps)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.parquet"]  # no temporary file left


def test_an_interrupted_save_leaves_the_previous_file(small_map, smaller_map, tmp_path, monkeypatch):
    path = tmp_path / "map.parquet"
    small_map.save(path)

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(bm.file.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        smaller_map.save(path)
    monkeypatch.undo()
    assert mb.BrakingMap.load(path).table.equals(small_map.table)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.parquet"]
