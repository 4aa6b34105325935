"""Outputs on a hostile disk: corruption found on read, a full disk named, writes durable.

Every output kind goes through krocktrav.files: .npy files carry a SHA-256 trailer that every
read verifies, Parquet its page checksums; a write that fails (a real 64 KiB tmpfs filled
up) names the file, says "no space left on device" and leaves nothing that looks complete.
"""

from __future__ import annotations

import errno
import os
import subprocess
import uuid
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from krocktrav import files as kio
from krocktrav.errors import DataError, KrockError, WriteError
from krocktrav.world.heightmap import Heightmap


def _array(n: int = 64) -> np.ndarray:
    return np.random.default_rng(0).normal(size=(n, 33, 33)).astype(np.float32)


def test_npy_round_trip_is_a_plain_npy_for_numpy(tmp_path):
    x = _array()
    kio.write_npy(tmp_path / "patches.npy", x)
    assert np.array_equal(kio.read_npy(tmp_path / "patches.npy"), x)
    assert np.array_equal(kio.read_npy(tmp_path / "patches.npy", mmap=True), x)
    # The checksum trailer comes after the data: numpy and other tools read it as usual.
    assert np.array_equal(np.load(tmp_path / "patches.npy"), x)
    assert np.array_equal(np.load(tmp_path / "patches.npy", mmap_mode="r"), x)
    assert not list(tmp_path.glob(".*.part"))


@pytest.mark.parametrize("where", ["header", "data", "last data byte", "trailer"])
def test_a_flipped_byte_is_an_error_naming_the_file(tmp_path, where):
    path = tmp_path / "patches.npy"
    kio.write_npy(path, _array())
    size = path.stat().st_size
    trailer = len(kio.NPY_TRAILER) + 65
    offset = {
        "header": 20,
        "data": size // 2,
        "last data byte": size - trailer - 1,
        "trailer": size - 10,
    }[where]
    raw = bytearray(path.read_bytes())
    raw[offset] ^= 0x40  # a float32 with a flipped exponent bit: silent NaN / inf before
    path.write_bytes(bytes(raw))
    for mmap in (False, True):
        with pytest.raises(DataError, match=f"{path}: checksum mismatch"):
            kio.read_npy(path, mmap=mmap)


def test_truncated_and_foreign_npy_are_errors_naming_the_file(tmp_path):
    path = tmp_path / "min.npy"
    kio.write_npy(path, _array(8))
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(DataError, match=f"{path}: no SHA-256 trailer"):
        kio.read_npy(path)
    plain = tmp_path / "plain.npy"
    np.save(plain, _array(8))  # not written by write_npy: no checksum to trust
    with pytest.raises(DataError, match=f"{plain}: no SHA-256 trailer"):
        kio.read_npy(plain)


def test_a_heightmap_with_a_flipped_byte_is_found(tmp_path):
    """terrain/<map>.npy through the class every stage loads it with."""
    hm = Heightmap(np.zeros((40, 50), np.float32), 0.1, (0.0, 0.0))
    hm.save(tmp_path / "m.npy")
    raw = bytearray((tmp_path / "m.npy").read_bytes())
    raw[300] ^= 0xFF
    (tmp_path / "m.npy").write_bytes(bytes(raw))
    with pytest.raises(DataError, match=r"m\.npy: checksum mismatch"):
        Heightmap.load(tmp_path / "m.npy")


@pytest.fixture
def small_disk(tmp_path):
    """A real 64 KiB tmpfs (needs root); skipped where it cannot be mounted."""
    mnt = tmp_path / f"disk-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
    try:
        yield mnt
    finally:
        # Lazily: a failed writer's file may still be open until its object is collected.
        subprocess.run(["umount", "-l", str(mnt)], check=True)


def _no_space(path: Path):
    return pytest.raises(WriteError, match=f"{path}: could not write: no space left on device")


def test_full_disk_names_the_file_and_leaves_nothing(small_disk):
    small = _array(4)  # 17 KiB: fits
    kio.write_npy(small_disk / "old.npy", small)
    big = _array(64)  # 279 KiB: does not
    with _no_space(small_disk / "patches.npy") as e:
        kio.write_npy(small_disk / "patches.npy", big)
    assert e.value.errno == errno.ENOSPC and isinstance(e.value, KrockError)
    assert not (small_disk / "patches.npy").exists()
    # Overwriting a complete file: the old one stays whole and readable.
    with _no_space(small_disk / "old.npy"):
        kio.write_npy(small_disk / "old.npy", big)
    assert np.array_equal(kio.read_npy(small_disk / "old.npy"), small)
    frame = pd.DataFrame({"x": np.random.default_rng(1).normal(size=50_000)})
    with _no_space(small_disk / "samples.parquet"):
        kio.write_parquet(small_disk / "samples.parquet", frame)
    with _no_space(small_disk / "card.json"):
        kio.write_json(small_disk / "card.json", {"x": "y" * 200_000})
    # No temporary left behind by any of the failed writes.
    assert sorted(p.name for p in small_disk.iterdir()) == ["old.npy"]


def test_enospc_at_the_write_call_is_named(tmp_path, monkeypatch):
    """Where no small filesystem can be made: the real write call raises as a full disk
    does (OSError ENOSPC from the file's write)."""

    def full(self, b):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(kio._Hashing, "write", full)
    with _no_space(tmp_path / "patches.npy"):
        kio.write_npy(tmp_path / "patches.npy", _array(4))
    assert list(tmp_path.iterdir()) == []


def test_writes_are_fsynced_file_then_folder(tmp_path, monkeypatch):
    """Durability: the temporary's data before the rename, the folder after it."""
    synced = []
    real = os.fsync

    def spy(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        return real(fd)

    monkeypatch.setattr(kio.os, "fsync", spy)
    kio.write_npy(tmp_path / "a.npy", _array(2))
    assert len(synced) == 2
    assert Path(synced[0]).name.startswith(".a.npy.") and synced[0].endswith(".part")
    assert Path(synced[1]) == tmp_path


def test_full_disk_under_a_simulation_names_the_mcap(small_disk, tmp_path):
    """foxglove's MCAP writer reports a full disk as a RuntimeError: still named."""
    from conftest import ROOT
    from krocktrav.config import validate
    from krocktrav.sim.simulate import run_job

    h = np.full((201, 251), 0.3, np.float32)
    Heightmap(h, 0.02, (-1.0, 0.5)).save(tmp_path / "flat.npy")
    cfg = validate(
        {
            "maps": {"train": ["x"], "test": ["y"]},
            "simulation": {"episodes_per_job": 1, "episode_s": 3.0, "spawn_margin_m": 0.44},
            "advancement": {"window_s": 1.0},
        },
        root=tmp_path,
    )
    cfg["robot"]["urdf"] = str(ROOT / "robots/krock/krock.urdf")
    (small_disk / "filler").write_bytes(b"x" * 60_000)  # 4 KiB left: a job's log needs more
    out = small_disk / "seed0.mcap"
    with _no_space(out) as e:
        run_job(cfg, "flat", str(tmp_path / "flat.npy"), 0, str(out))
    assert e.value.errno == errno.ENOSPC
    assert [p.name for p in small_disk.iterdir()] == ["filler"]


def test_an_input_error_inside_a_write_keeps_its_own_message(tmp_path):
    """A missing input read while writing an output is not reported as a failed write."""
    with pytest.raises(DataError, match=r"in\.npy: file does not exist") as e:
        with kio.atomic_path(tmp_path / "out.npy"):
            kio.read_npy(tmp_path / "in.npy")
    assert not isinstance(e.value, WriteError)
    assert list(tmp_path.iterdir()) == []
