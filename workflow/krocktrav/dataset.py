"""Dataset assembly: which samples of which map go to train, validation and each test set.

A split is an index (samples.parquet rows with the map's patch folder), not a copy: the
patches stay in each map's patches.npy and load by memory map.
"""

from __future__ import annotations

import fnmatch
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from .io import write_json, write_parquet


def match(names: list[str], patterns: list[str]) -> list[str]:
    return sorted({n for n in names for p in patterns if fnmatch.fnmatchcase(n, p)})


def roles(
    map_names: list[str], maps_cfg: dict, validation_by: str = "runs"
) -> dict[str, list[str]]:
    """train / validation / test map names from the config's glob patterns.

    A map may have one role only: test maps are never trained or validated on.
    """
    test = match(map_names, maps_cfg["test"])
    val = match(map_names, maps_cfg.get("validation", [])) if validation_by == "maps" else []
    train = [m for m in match(map_names, maps_cfg["train"]) if m not in val]
    overlap = set(test) & (set(train) | set(val))
    if overlap:
        raise ValueError(f"maps {sorted(overlap)} match both maps.test and maps.train/validation")
    if validation_by == "maps" and not val:
        raise ValueError("dataset.validation_by is 'maps' but maps.validation matches no map")
    return {"train": train, "validation": val, "test": test}


def _run_is_validation(df: pd.DataFrame, fraction: float, seed: int) -> np.ndarray:
    """Hold out whole runs (map, seed, episode), chosen by a stable hash, not by position."""
    keys = df["map"].astype(str) + "/" + df["seed"].astype(str) + "/" + df["episode"].astype(str)
    codes, uniques = pd.factorize(keys)
    h = np.array([zlib.crc32(f"{seed}:{u}".encode()) for u in uniques], dtype=np.uint64)
    return (h[codes] % 10_000) < fraction * 10_000


def build(cfg: dict, patch_dirs: list[str], out_dir: str) -> dict:
    dcfg = cfg["dataset"]
    by_map = {}
    for d in patch_dirs:
        s = pd.read_parquet(Path(d) / "samples.parquet")
        by_map[Path(d).name] = s.assign(patch_dir=str(d), index=np.arange(len(s)))
    r = roles(list(by_map), cfg["maps"], dcfg["validation_by"])
    out = Path(out_dir)
    splits: dict[str, pd.DataFrame] = {}
    train = pd.concat([by_map[m] for m in r["train"]], ignore_index=True)
    if dcfg["validation_by"] == "runs":
        is_val = _run_is_validation(train, dcfg["validation_fraction"], dcfg["seed"])
        splits["validation"] = train[is_val]
        splits["train"] = train[~is_val]
    else:
        splits["train"] = train
        splits["validation"] = pd.concat([by_map[m] for m in r["validation"]], ignore_index=True)
    for m in r["test"]:
        splits[f"test_{m}"] = by_map[m]
    card = {"roles": r, "validation_by": dcfg["validation_by"], "splits": {}}
    for name, s in splits.items():
        if s.empty:
            raise ValueError(f"dataset split '{name}' is empty (maps {r})")
        write_parquet(out / f"{name}.parquet", s.reset_index(drop=True))
        card["splits"][name] = {
            "samples": int(len(s)),
            "traversable": int(s["label"].sum()),
            "traversable_fraction": float(s["label"].mean()),
            "maps": sorted(s["map"].astype(str).unique().tolist()),
        }
    write_json(out / "card.json", card)
    return card


class PatchSet:
    """Patches and labels of one split, gathered from the maps' memory-mapped arrays."""

    def __init__(self, split_parquet: str | Path):
        self.samples = pd.read_parquet(split_parquet)
        self._arrays = {d: np.load(Path(d) / "patches.npy", mmap_mode="r")
                        for d in self.samples["patch_dir"].unique()}
        self.labels = self.samples["label"].to_numpy().astype(np.float32)

    def __len__(self) -> int:
        return len(self.samples)

    def patches(self, rows: np.ndarray | None = None) -> np.ndarray:
        s = self.samples if rows is None else self.samples.iloc[rows]
        out = np.empty((len(s), *next(iter(self._arrays.values())).shape[1:]), np.float32)
        index = s["index"].to_numpy()
        for d, g in s.groupby("patch_dir", sort=False).indices.items():
            out[g] = self._arrays[d][index[g]]
        return out
