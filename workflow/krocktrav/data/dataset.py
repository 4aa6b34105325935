"""Dataset assembly: which samples of which map go to train, validation and each test set.

A split is an index (samples.parquet rows with the map's patch folder), not a copy: the
patches stay in each map's patches.npy and load by memory map. The dataset card of a
build (card.json, card.md, histograms and a gallery) is data.dataset_card's.
"""

from __future__ import annotations

import fnmatch
import logging
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.errors import DataError, MissingFileError
from krocktrav.files import (
    read_json,
    read_npy,
    read_parquet,
    write_json,
    write_parquet,
)

log = logging.getLogger(__name__)

# geometry.json keys that must agree between maps: one model reads every split.
_SHARED_GEOMETRY = (
    "pixels",
    "resolution_m",
    "behind_m",
    "ahead_m",
    "threshold_m",
    "window_s",
    "heading_window_s",
    "terrain_footprint",  # footprint.json: the same for every map of a study
)


def match(names: list[str], patterns: list[str]) -> list[str]:
    return sorted({n for n in names for p in patterns if fnmatch.fnmatchcase(n, p)})


def roles(
    map_names: list[str], maps_cfg: dict, validation_by: str = "runs"
) -> dict[str, list[str]]:
    """train / validation / test map names from the config's glob patterns.

    A map may have one role only: test maps are never trained or validated on. With
    validation_by = "maps" the maps matching maps.validation are held out of training.
    """
    test = match(map_names, maps_cfg["test"])
    val = match(map_names, maps_cfg.get("validation", [])) if validation_by == "maps" else []
    train = [m for m in match(map_names, maps_cfg["train"]) if m not in val]
    overlap = set(test) & (set(train) | set(val))
    if overlap:
        raise DataError(f"maps {sorted(overlap)} match both maps.test and maps.train/validation")
    if validation_by == "maps" and not val:
        raise DataError("dataset.validation_by is 'maps' but maps.validation matches no map")
    return {"train": train, "validation": val, "test": test}


def _run_is_validation(df: pd.DataFrame, fraction: float, seed: int) -> np.ndarray:
    """Hold out round(fraction x runs) whole runs (map, seed, episode), at least one.

    Runs are ranked by a stable hash of their key (not by position, so no map or time
    order leaks in) and the first ones taken: the share is exact even with few runs, and
    adding runs moves few others between the sets.
    """
    keys = df["map"].astype(str) + "/" + df["seed"].astype(str) + "/" + df["episode"].astype(str)
    codes, uniques = pd.factorize(keys)
    if len(uniques) < 2:
        raise DataError(
            f"dataset.validation_by 'runs' needs at least 2 training runs, got {len(uniques)}"
        )
    h = np.array([zlib.crc32(f"{seed}:{u}".encode()) for u in uniques], dtype=np.uint64)
    k = min(len(uniques) - 1, max(1, round(fraction * len(uniques))))
    held = np.zeros(len(uniques), bool)
    held[np.argsort(h, kind="stable")[:k]] = True
    return held[codes]


def _read_map(d: Path) -> tuple[pd.DataFrame, dict]:
    for f in ("samples.parquet", "geometry.json", "patches.npy"):
        if not (d / f).exists():
            raise MissingFileError(f"patch folder {d} has no {f} (run `krocktrav patches` first)")
    s = read_parquet(d / "samples.parquet")
    geo = read_json(d / "geometry.json")
    n = read_npy(d / "patches.npy", mmap=True).shape[0]
    if n != len(s):
        raise DataError(f"{d}: patches.npy has {n} patches but samples.parquet {len(s)} rows")
    if len(s) and (s["map"].astype(str) != d.name).any():
        raise DataError(f"{d}: samples.parquet holds samples of another map than '{d.name}'")
    # A split row points at patch `index` of its map's patches.npy; no paths are stored.
    s = s.assign(index=np.arange(len(s)))
    # Patches that draw on no-data show invented heights: no split holds them (counted).
    if "touches_nodata" in s:
        on_nodata = s["touches_nodata"].to_numpy()
        skipped = {**geo.get("skipped", {}), "touching_nodata": int(on_nodata.sum())}
        s, geo = s[~on_nodata].reset_index(drop=True), {**geo, "skipped": skipped}
    return s, geo


def check_geometry(geos: dict[str, dict]) -> dict:
    first_map, first = next(iter(geos.items()))
    for m, g in geos.items():
        diff = {k: (first.get(k), g.get(k)) for k in _SHARED_GEOMETRY if g.get(k) != first.get(k)}
        if diff:
            raise DataError(f"patch geometry of map {m} differs from {first_map}: {diff}")
    return {k: first.get(k) for k in _SHARED_GEOMETRY}


def split_stats(s: pd.DataFrame) -> dict:
    lab = s["label"].to_numpy()
    per_run = s.groupby(["map", "seed", "episode"], observed=True).size()
    return {
        "samples": int(len(s)),
        "traversable": int(lab.sum()),
        "not_traversable": int(len(lab) - lab.sum()),
        "traversable_fraction": float(lab.mean()) if len(lab) else float("nan"),
        # Windows that reach a flip: among the not traversable ones.
        "failure_windows": int(s["failure"].sum()) if "failure" in s else 0,
        # Runs (map, seed, episode) with samples: what a bootstrap interval resamples.
        "runs": int(len(per_run)),
        "samples_per_run": {
            "mean": float(per_run.mean()) if len(per_run) else 0.0,
            "min": int(per_run.min()) if len(per_run) else 0,
            "max": int(per_run.max()) if len(per_run) else 0,
        },
        "maps": sorted(s["map"].astype(str).unique().tolist()),
    }


def read_maps(patch_dirs: list[str]) -> tuple[dict[str, pd.DataFrame], dict[str, dict]]:
    if not patch_dirs:
        raise DataError("dataset: no patch folders given")
    by_map: dict[str, pd.DataFrame] = {}
    geos: dict[str, dict] = {}
    for d in patch_dirs:
        name = Path(d).name
        if name in by_map:
            raise DataError(f"dataset: map {name} given twice ({d})")
        by_map[name], geos[name] = _read_map(Path(d))
    empty = sorted(m for m, s in by_map.items() if s.empty)
    if empty:
        raise DataError(f"dataset: maps {empty} have no samples (see their geometry.json)")
    return by_map, geos


def build(
    cfg: dict,
    train_maps: list[str],
    validation_maps: list[str],
    patch_dirs: list[str],
    out_dir: str,
) -> dict:
    """Write the train and validation index tables from the training (and validation) maps,
    and geometry.json, the patch geometry they share (every test set must match it).

    With `dataset.validation_by` runs, `validation_maps` must be empty: whole runs of the
    training maps are held out instead."""
    dcfg = cfg["dataset"]
    by_map, geos = read_maps(patch_dirs)
    shared = check_geometry(geos)
    r = {"train": list(train_maps), "validation": list(validation_maps)}
    if not r["train"]:
        raise DataError("dataset: no training map given")
    if (dcfg["validation_by"] == "maps") != bool(r["validation"]):
        raise DataError(
            f"dataset: validation_by is '{dcfg['validation_by']}' but validation maps are "
            f"{r['validation']} (validation maps go with validation_by 'maps' only)"
        )
    missing = sorted(set(r["train"] + r["validation"]) - set(by_map))
    unused = sorted(set(by_map) - set(r["train"]) - set(r["validation"]))
    if missing or unused:
        raise DataError(
            f"dataset: patch folders {sorted(by_map)} do not match the training and "
            f"validation maps (missing {missing}, not used {unused})"
        )
    train = pd.concat([by_map[m] for m in r["train"]], ignore_index=True)
    if dcfg["validation_by"] == "runs":
        is_val = _run_is_validation(train, dcfg["validation_fraction"], dcfg["seed"])
        splits = {"train": train[~is_val], "validation": train[is_val]}
    else:
        val = pd.concat([by_map[m] for m in r["validation"]], ignore_index=True)
        splits = {"train": train, "validation": val}
    for name, s in splits.items():
        if s.empty:
            raise DataError(
                f"dataset split '{name}' is empty (maps {r}, validation by "
                f"{dcfg['validation_by']}: too few runs for the fraction?)"
            )
    out = Path(out_dir)
    for name, s in splits.items():
        write_parquet(out / f"{name}.parquet", s.reset_index(drop=True))
    write_json(out / "geometry.json", shared)
    log.info(
        "dataset %s: %s",
        out,
        ", ".join(
            f"{k} {len(v)} samples ({v['label'].mean():.3f} traversable)" for k, v in splits.items()
        ),
    )
    return {"roles": r, "geometry": shared}


def build_test_set(patch_dir: str, geometry_json: str, out_parquet: str) -> dict:
    """The test set of one held-out map: its samples as an index table, after checking that
    its patches have the geometry the model was trained on."""
    d = Path(patch_dir)
    (s, geo), shared = _read_map(d), read_json(geometry_json)
    diff = {k: (shared.get(k), geo.get(k)) for k in _SHARED_GEOMETRY if geo.get(k) != shared.get(k)}
    if diff:
        raise DataError(
            f"{d / 'geometry.json'}: patch geometry differs from the training set's "
            f"{geometry_json}: {diff} (training, this map)"
        )
    if s.empty:
        raise DataError(f"{d}: map '{d.name}' has no samples (see its geometry.json)")
    write_parquet(out_parquet, s)
    stats = split_stats(s)
    log.info("test set %s: %d samples, %d runs", d.name, stats["samples"], stats["runs"])
    return stats


class PatchSet:
    """Patches and labels of one split, gathered from the maps' memory-mapped arrays.

    `samples` is a split table (or its Parquet file) whose rows name a `map` and an `index`
    into that map's patches.npy; `patch_dirs` are the maps' patch folders (named after the
    map), the files a rule declares as its inputs.
    """

    def __init__(self, samples: pd.DataFrame | str | Path, patch_dirs: dict[str, str] | list[str]):
        if not isinstance(samples, pd.DataFrame):
            samples = read_parquet(samples)
        self.samples = samples.reset_index(drop=True)
        if not isinstance(patch_dirs, dict):
            patch_dirs = {Path(d).name: str(d) for d in patch_dirs}
        maps = sorted(self.samples["map"].astype(str).unique())
        missing = [m for m in maps if m not in patch_dirs]
        if missing:
            raise DataError(f"patch sets: no patch folder given for maps {missing}")
        self._arrays = {m: read_npy(Path(patch_dirs[m]) / "patches.npy", mmap=True) for m in maps}
        shapes = {a.shape[1:] for a in self._arrays.values()}
        if len(shapes) > 1:
            raise DataError(f"patch arrays of {list(self._arrays)} differ in shape: {shapes}")
        self.shape = shapes.pop() if shapes else (0, 0)
        self.labels = self.samples["label"].to_numpy().astype(np.float32)

    def __len__(self) -> int:
        return len(self.samples)

    def patches(self, rows: np.ndarray | None = None) -> np.ndarray:
        s = self.samples if rows is None else self.samples.iloc[rows]
        out = np.empty((len(s), *self.shape), np.float32)
        index = s["index"].to_numpy()
        for m, g in s.groupby(s["map"].astype(str), sort=False).indices.items():
            # Sorted reads from the memory map; g keeps the caller's order.
            order = np.argsort(index[g], kind="stable")
            out[g[order]] = self._arrays[m][index[g][order]]
        return out
