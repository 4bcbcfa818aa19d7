"""Shards: atomic writes; corrupt, truncated or mis-shaped shards raise errors naming the file; data check."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from idvs.cli import main
from idvs.data import shards as sh
from tests.data.test_collect import copy_dataset, make_tiny_dataset


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    return make_tiny_dataset(tmp_path_factory.mktemp("ds") / "tiny")


def _first(root: Path) -> tuple[dict, sh.ShardInfo]:
    m = sh.read_manifest(root)
    return m, sh.manifest_shards(m)[0]


def _rewrite(root: Path, mutate) -> Path:
    """Rewrite the first shard with `mutate(arrays)` applied and a manifest entry that matches its bytes."""
    m, info = _first(root)
    path = root / info.file
    arrays = {k: np.array(v) for k, v in sh.open_shard(path, sh.manifest_schema(m), info).items()}
    header = {"frames": info.frames}
    mutate(arrays, header)
    new = sh.write_shard(path, arrays, header)
    ep = next(iter(m["episodes"].values()))
    ep["shards"][0] = {**new.to_dict(), "frames": info.frames}
    sh.write_manifest(root, m)
    return path


def test_flipped_bytes_fail_checksum_naming_file(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    m, info = _first(root)
    path = root / info.file
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(sh.ShardError, match=rf"{info.file}.*sha256"):
        sh.open_shard(path, sh.manifest_schema(m), info)


def test_truncated_shard_names_file(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    m, info = _first(root)
    path = root / info.file
    path.write_bytes(path.read_bytes()[: info.bytes // 2])
    with pytest.raises(sh.ShardError, match=rf"{info.file}.*truncated"):
        sh.open_shard(path, sh.manifest_schema(m), info)
    # without a manifest entry the archive itself is unreadable
    with pytest.raises(sh.ShardError, match=rf"{info.file}.*(unreadable|truncated)"):
        sh.open_shard(path, sh.manifest_schema(m))


@pytest.mark.parametrize("mutate, msg", [
    (lambda a, h: a.pop("density"), r"missing key\(s\) \['density'\]"),
    (lambda a, h: a.__setitem__("speed", a["speed"].astype(np.float64)), "'speed' has dtype float64"),
    (lambda a, h: a.__setitem__("rgb_front", a["rgb_front"][:, :95]), "'rgb_front' has shape"),
    (lambda a, h: a.__setitem__("waypoints", a["waypoints"][:-1]), "'waypoints' has shape"),
    (lambda a, h: a.__setitem__("events_front_offsets", a["events_front_offsets"][::-1].copy()), "offsets"),
    (lambda a, h: a.__setitem__("extra", np.zeros(3)), r"unexpected key\(s\) \['extra'\]"),
])
def test_schema_violations_name_file_and_key(tiny_dataset, tmp_path, mutate, msg):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    path = _rewrite(root, mutate)
    m, info = _first(root)
    with pytest.raises(sh.ShardError, match=msg) as e:
        sh.open_shard(path, sh.manifest_schema(m), info)
    assert path.name in str(e.value)


def test_wrong_frame_count(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    m = json.loads((root / sh.MANIFEST).read_text())
    next(iter(m["episodes"].values()))["shards"][0]["frames"] += 1
    sh.write_manifest(root, m)
    frames, problems = sh.check_dataset(root)
    assert len(problems) == 1 and "manifest says 13" in problems[0]


def test_data_check_lists_damaged_files(tiny_dataset, tmp_path, capsys):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    assert main(["data", "check", str(root)]) == 0
    _, info = _first(root)
    p = root / info.file
    p.write_bytes(p.read_bytes()[:-100])
    capsys.readouterr()
    assert main(["data", "check", str(root)]) == 1
    out = capsys.readouterr()
    assert f"DAMAGED {p}" in out.out and "1 damaged file" in out.err
    assert main(["data", "check", str(tmp_path / "nowhere")]) == 1


def test_write_is_atomic(tmp_path):
    good = {"a": np.arange(4)}
    info = sh.write_shard(tmp_path / "s.npz", good, {"frames": 4})
    assert info.frames == 4 and info.sha256 == sh.sha256_file(tmp_path / "s.npz")
    with pytest.raises(ValueError):  # object arrays cannot be written: the old shard stays, no temp is left
        sh.write_shard(tmp_path / "s.npz", {"a": np.array([object()])}, {"frames": 1})
    assert sh.sha256_file(tmp_path / "s.npz") == info.sha256
    assert [p.name for p in tmp_path.iterdir()] == ["s.npz"]


def test_memmap_and_deflated_read_the_same(tmp_path):
    arrays = {"x": np.arange(24, dtype=np.float32).reshape(2, 3, 4), "e": np.zeros(0, sh.EVENT_DTYPE)}
    for compress in (False, True):
        info = sh.write_shard(tmp_path / f"{compress}.npz", arrays, {"frames": 2}, compress=compress)
        schema = {"x": sh.ArraySpec((3, 4), "float32"), "e": sh.ArraySpec((), "EVENT_DTYPE", "events")}
        got = sh.open_shard(tmp_path / info.file, schema, info)
        assert isinstance(got["x"], np.memmap) != compress
        assert np.array_equal(got["x"], arrays["x"]) and got["e"].dtype == sh.EVENT_DTYPE
