"""Shards: atomic writes; corrupt, truncated or mis-shaped shards raise errors naming the file; data check;
a dataset of an older format is refused with the command that regenerates it."""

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


def test_layout_is_a_directory_of_npy_files(tiny_dataset):
    m, info = _first(tiny_dataset)
    path = tiny_dataset / info.file
    assert path.is_dir() and info.file.endswith(sh.SHARD_SUFFIX)
    assert sorted(p.name for p in path.iterdir()) == sorted(info.members)
    assert {n for n in info.members if n != sh.HEADER_MEMBER} == {f"{k}.npy" for k in m["keys"]}
    assert info.bytes == sum(p.stat().st_size for p in path.iterdir())
    assert info.sha256 == sh.part_digest(info.members)
    a = np.load(path / "rgb_front.npy", mmap_mode="r")  # each array is a plain .npy file
    assert isinstance(a, np.memmap) and a.shape[0] == info.frames
    assert m["format"] == sh.FORMAT and m["schema_version"] == sh.SCHEMA_VERSION == 2


def test_flipped_bytes_fail_checksum_naming_file(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    m, info = _first(root)
    path = root / info.file / "rgb_front.npy"
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(sh.ShardError, match=rf"{info.file}/rgb_front.npy.*sha256.*corrupted"):
        sh.open_shard(root / info.file, sh.manifest_schema(m), info)


def test_truncated_shard_names_file(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    m, info = _first(root)
    path = root / info.file / "rgb_front.npy"
    path.write_bytes(path.read_bytes()[: info.members["rgb_front.npy"].bytes // 2])
    with pytest.raises(sh.ShardError, match=rf"{info.file}/rgb_front.npy.*truncated"):
        sh.open_shard(root / info.file, sh.manifest_schema(m), info)
    # without a manifest entry the array file itself is unreadable
    with pytest.raises(sh.ShardError, match=rf"{info.file}/rgb_front.npy.*(unreadable|truncated)"):
        sh.open_shard(root / info.file, sh.manifest_schema(m))


def test_missing_or_unexpected_member_file(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    m, info = _first(root)
    path = root / info.file
    (path / "density.npy").unlink()
    with pytest.raises(sh.ShardError, match=r"member file\(s\) \['density.npy'\] missing"):
        sh.open_shard(path, sh.manifest_schema(m), info)
    with pytest.raises(sh.ShardError, match=r"missing key\(s\) \['density'\]"):
        sh.open_shard(path, sh.manifest_schema(m))
    root = copy_dataset(tiny_dataset, tmp_path / "ds2")
    (root / info.file / "notes.txt").write_text("x")
    with pytest.raises(sh.ShardError, match=r"unexpected file\(s\) \['notes.txt'\]"):
        sh.open_shard(root / info.file, sh.manifest_schema(m), info)
    (root / info.file).rename(root / "elsewhere")
    assert "shard directory missing" in sh.check_dataset(root)[1][0]


def test_old_format_is_refused_with_the_regenerate_command(tiny_dataset, tmp_path, capsys):
    root = copy_dataset(tiny_dataset, tmp_path / "old")
    m = json.loads((root / sh.MANIFEST).read_text())
    m.update(schema_version=1, format="idvs-shard-npz")  # what the zip-shard code wrote
    (root / sh.MANIFEST).write_text(json.dumps(m))
    msg = r"format 'idvs-shard-npz' version 1.*regenerate the dataset with `idvs collect --recipe train --rig tiny"
    with pytest.raises(sh.ShardError, match=msg):
        sh.read_manifest(root)
    assert main(["data", "check", str(root)]) == 1
    assert "regenerate the dataset with `idvs collect" in capsys.readouterr().out
    assert main(["collect", "--out", str(root), "--frames", "2", "--quiet"]) == 2  # never resumed into
    assert "regenerate the dataset" in capsys.readouterr().err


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
    p = root / info.file / "lidar_bev.npy"
    p.write_bytes(p.read_bytes()[:-100])
    capsys.readouterr()
    assert main(["data", "check", str(root)]) == 1
    out = capsys.readouterr()
    assert f"DAMAGED {p}" in out.out and "1 damaged file" in out.err
    q = root / info.file / "waypoints.npy"  # a second damaged file in the same shard is listed too
    raw = bytearray(q.read_bytes())
    raw[-1] ^= 0xFF
    q.write_bytes(bytes(raw))
    assert main(["data", "check", str(root)]) == 1
    out = capsys.readouterr()
    assert f"DAMAGED {p}" in out.out and f"DAMAGED {q}" in out.out and "2 damaged file" in out.err
    assert main(["data", "check", str(tmp_path / "nowhere")]) == 1


def test_write_is_atomic(tmp_path):
    good = {"a": np.arange(4)}
    schema = {"a": sh.ArraySpec((), "int64")}
    info = sh.write_shard(tmp_path / "s.shard", good, {"frames": 4})
    assert info.frames == 4 and info.members["a.npy"].sha256 == sh.sha256_file(tmp_path / "s.shard" / "a.npy")
    with pytest.raises(ValueError):  # object arrays cannot be written: the old shard stays, no temp is left
        sh.write_shard(tmp_path / "s.shard", {"a": np.array([object()])}, {"frames": 1})
    assert np.array_equal(sh.open_shard(tmp_path / "s.shard", schema, info)["a"], good["a"])  # sha256 verified
    assert [p.name for p in tmp_path.iterdir()] == ["s.shard"]
    new = sh.write_shard(tmp_path / "s.shard", {"a": np.arange(3)}, {"frames": 3})  # replacing a shard
    assert np.array_equal(sh.open_shard(tmp_path / "s.shard", schema, new)["a"], np.arange(3))
    assert [p.name for p in tmp_path.iterdir()] == ["s.shard"]


def test_memmap_and_deflated_read_the_same(tmp_path):
    arrays = {"x": np.arange(24, dtype=np.float32).reshape(2, 3, 4), "e": np.zeros(0, sh.EVENT_DTYPE)}
    for compress in (False, True):
        info = sh.write_shard(tmp_path / f"{compress}.shard", arrays, {"frames": 2}, compress=compress)
        schema = {"x": sh.ArraySpec((3, 4), "float32"), "e": sh.ArraySpec((), "EVENT_DTYPE", "events")}
        got = sh.open_shard(tmp_path / info.file, schema, info)
        assert isinstance(got["x"], np.memmap) != compress
        assert np.array_equal(got["x"], arrays["x"]) and got["e"].dtype == sh.EVENT_DTYPE
