"""Dataset assembly: which samples of which map go to train, validation and each test set.

A split is an index (samples.parquet rows with the map's patch folder), not a copy: the
patches stay in each map's patches.npy and load by memory map. Every build writes a
dataset card: card.json, card.md, advancement.png (histograms) and gallery.png.
"""

from __future__ import annotations

import fnmatch
import logging
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.errors import DataError, MissingFileError
from krocktrav.figures import pyplot, save_figure
from krocktrav.files import (
    atomic_path,
    read_json,
    read_npy,
    read_parquet,
    write_json,
    write_parquet,
)

log = logging.getLogger(__name__)

GALLERY_PER_CLASS = 8
# geometry.json keys that must agree between maps: one model reads every split.
_SHARED_GEOMETRY = (
    "pixels",
    "resolution_m",
    "behind_m",
    "ahead_m",
    "threshold_m",
    "window_s",
    "heading_window_s",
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


def _check_geometry(geos: dict[str, dict]) -> dict:
    first_map, first = next(iter(geos.items()))
    for m, g in geos.items():
        diff = {k: (first.get(k), g.get(k)) for k in _SHARED_GEOMETRY if g.get(k) != first.get(k)}
        if diff:
            raise DataError(f"patch geometry of map {m} differs from {first_map}: {diff}")
    return {k: first.get(k) for k in _SHARED_GEOMETRY}


def _split_stats(s: pd.DataFrame) -> dict:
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


def _map_stats(s: pd.DataFrame, geo: dict, role: str) -> dict:
    adv = s["advancement"].to_numpy()
    out = s["outside_fraction"].to_numpy() if "outside_fraction" in s else np.zeros(len(s))
    stats = {k: v for k, v in _split_stats(s).items() if k != "maps"}
    episodes = geo.get("episodes", {})
    return {
        "role": role,
        **stats,
        # One class only: AUC is undefined and accuracy says nothing; means over maps
        # leave such maps out.
        "single_class": stats["traversable"] in (0, stats["samples"]),
        # Simulated episodes by how they ended; flips are failures (labelled), edges and
        # time-outs censor the episode.
        "episodes": episodes,
        "flips": int(episodes.get("flipped", 0)),
        "flip_fraction": episodes.get("flipped", 0) / episodes["simulated"]
        if episodes.get("simulated")
        else None,
        "advancement_m": {
            q: float(np.percentile(adv, p)) if len(adv) else None
            for q, p in (("p5", 5), ("p50", 50), ("p95", 95))
        },
        "with_outside_pixels": int((out > 0).sum()),
        "skipped": geo.get("skipped", {}),
        "cleaning": geo.get("cleaning", {}),
    }


def _read_maps(patch_dirs: list[str]) -> tuple[dict[str, pd.DataFrame], dict[str, dict]]:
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
    by_map, geos = _read_maps(patch_dirs)
    shared = _check_geometry(geos)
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
    stats = _split_stats(s)
    log.info("test set %s: %d samples, %d runs", d.name, stats["samples"], stats["runs"])
    return stats


def card(cfg: dict, split_parquets: list[str], patch_dirs: list[str], out_dir: str) -> dict:
    """The dataset card of a study: card.json, card.md, advancement.png and gallery.png,
    from its train / validation / test_<map> tables and every map's patch folder."""
    dcfg = cfg["dataset"]
    by_map, geos = _read_maps(patch_dirs)
    shared = _check_geometry(geos)
    splits = {Path(p).stem: read_parquet(p) for p in split_parquets}
    for need in ("train", "validation"):
        if need not in splits:
            raise DataError(f"dataset card: no {need}.parquet among {split_parquets}")
    r = {
        "train": sorted(splits["train"]["map"].astype(str).unique()),
        "validation": sorted(
            set(splits["validation"]["map"].astype(str)) - set(splits["train"]["map"].astype(str))
        ),
        "test": sorted(k.removeprefix("test_") for k in splits if k.startswith("test_")),
    }
    role_of = {m: role for role, ms in r.items() for m in ms}
    unused = sorted(set(by_map) - set(role_of))
    out = Path(out_dir)
    c = {
        "roles": r,
        "unused_maps": unused,
        "validation_by": dcfg["validation_by"],
        "validation_fraction": dcfg["validation_fraction"]
        if dcfg["validation_by"] == "runs"
        else None,
        "geometry": shared,
        "splits": {name: _split_stats(s) for name, s in splits.items()},
        "maps": {m: _map_stats(by_map[m], geos[m], role_of.get(m, "unused")) for m in by_map},
        "files": {"card_md": "card.md", "histogram": "advancement.png", "gallery": "gallery.png"},
    }
    c["single_class_maps"] = sorted(m for m, st in c["maps"].items() if st["single_class"])
    _histograms(splits, shared["threshold_m"], out / "advancement.png")
    dirs = {Path(d).name: d for d in patch_dirs}
    _gallery(splits["train"], dirs, shared, out / "gallery.png", dcfg["seed"])
    with atomic_path(out / "card.md") as tmp:
        tmp.write_text(card_markdown(c))
    write_json(out / "card.json", c)
    return c


def card_markdown(card: dict) -> str:
    g = card["geometry"]
    val = (
        f"held-out runs ({card['validation_fraction']:.0%} of the training runs, by hash)"
        if card["validation_by"] == "runs"
        else f"held-out maps {card['roles']['validation']}"
    )
    lines = [
        "# Dataset card",
        "",
        f"Patches {g['pixels']}x{g['pixels']} px at {g['resolution_m']} m/px: "
        f"{g['behind_m']:.2f} m behind the pose, {g['ahead_m']:.2f} m ahead, oriented by the "
        "stride-averaged heading. Label: traversable iff advancement over "
        f"{g['window_s']} s > {g['threshold_m']:.3f} m and the window reaches no flip.",
        f"Validation: {val}. Each test map is its own test set.",
        "",
        "## Splits",
        "",
        "| split | samples | traversable | not traversable (failure windows) "
        "| traversable share | runs | samples per run | maps |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, s in card["splits"].items():
        lines.append(
            f"| {name} | {s['samples']} | {s['traversable']} | {s['not_traversable']} "
            f"({s['failure_windows']}) | {s['traversable_fraction']:.3f} | {s['runs']} "
            f"| {s['samples_per_run']['mean']:.1f} | {', '.join(s['maps'])} |"
        )
    lines += [
        "",
        "## Maps",
        "",
        "Failure windows: windows that reach a flip, kept and labelled not traversable. "
        "Episodes: simulated runs by how they ended (time / edge / flipped). "
        "**single class** marks a map whose samples are all one class: its AUC is "
        "undefined and means over maps leave it out.",
        "",
        "| map | role | samples | traversable | not traversable (failure windows) "
        "| traversable share | runs with samples | episodes time / edge / flipped "
        "| advancement p5 / p50 / p95 (m) | skipped |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m, s in card["maps"].items():
        a = s["advancement_m"]
        skipped = ", ".join(f"{k} {v}" for k, v in s["skipped"].items() if v) or "none"
        e = s["episodes"]
        ends = f"{e.get('time', 0)} / {e.get('edge', 0)} / {e.get('flipped', 0)}" if e else "n/a"
        share = f"{s['traversable_fraction']:.3f}" + (
            " **single class**" if s["single_class"] else ""
        )
        lines.append(
            f"| {m} | {s['role']} | {s['samples']} | {s['traversable']} "
            f"| {s['not_traversable']} ({s['failure_windows']}) | {share} | {s['runs']} "
            f"| {ends} | {a['p5']:.3f} / {a['p50']:.3f} / {a['p95']:.3f} | {skipped} |"
        )
    if card["single_class_maps"]:
        lines += [
            "",
            f"Single-class maps (left out of means over maps): {card['single_class_maps']}.",
        ]
    if card["unused_maps"]:
        lines += ["", f"Maps given but matching no role (not used): {card['unused_maps']}."]
    lines += [
        "",
        "## Advancement",
        "",
        "![advancement histograms](advancement.png)",
        "",
        "## Example patches (training split)",
        "",
        "![gallery](gallery.png)",
        "",
    ]
    return "\n".join(lines)


def _histograms(splits: dict[str, pd.DataFrame], threshold: float, path: Path) -> None:
    plt = pyplot()
    n = len(splits)
    # A grid of at most 4 panels a row: one row of 20 panels reads as a strip of dots.
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False, sharex=True
    )
    allv = np.concatenate([s["advancement"].to_numpy() for s in splits.values()])
    bins = np.linspace(min(allv.min(), -0.1), allv.max() + 1e-6, 41)
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax, (name, s) in zip(axes.flat, splits.items(), strict=False):
        for m, g in s.groupby(s["map"].astype(str)):
            ax.hist(g["advancement"], bins=bins, histtype="step", label=f"{m} ({len(g)})")
        ax.axvline(threshold, color="k", ls="--", lw=1)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("advancement (m)")
        ax.legend(fontsize=6)
    for ax in axes[:, 0]:
        ax.set_ylabel("samples")
    fig.suptitle(f"advancement per split and map; dashed: threshold {threshold:.3f} m", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def _gallery(s: pd.DataFrame, dirs: dict[str, str], geo: dict, path: Path, seed: int) -> None:
    """GALLERY_PER_CLASS random examples of each class (rows), pose marked, robot moving right."""
    plt = pyplot()
    rng = np.random.default_rng(seed)
    fig, axes = plt.subplots(
        2,
        GALLERY_PER_CLASS,
        figsize=(1.5 * GALLERY_PER_CLASS + 1, 4.0),
        squeeze=False,
        layout="constrained",
    )
    res, pc = geo["resolution_m"], geo["behind_m"] / geo["resolution_m"]
    pr = (geo["pixels"] - 1) / 2
    picks = {}
    for label in (1, 0):
        rows = np.flatnonzero(s["label"].to_numpy() == label)
        picks[label] = np.sort(rng.choice(rows, min(len(rows), GALLERY_PER_CLASS), replace=False))
    patch_list = [PatchSet(s, dirs).patches(picks[k]) for k in (1, 0)]
    lim = max([float(np.abs(p).max()) for p in patch_list if len(p)] + [0.05])
    for ax_row, label, patches in zip(axes, (1, 0), patch_list, strict=True):
        for j, ax in enumerate(ax_row):
            ax.set_xticks([])
            ax.set_yticks([])
            if j >= len(patches):
                ax.axis("off")
                continue
            row = s.iloc[picks[label][j]]
            im = ax.imshow(
                patches[j],
                cmap="terrain",
                vmin=-lim,
                vmax=lim,
                extent=(-pc * res, (geo["pixels"] - 1 - pc) * res, -pr * res, pr * res),
            )
            ax.plot(0, 0, "r+", ms=8)
            ax.set_title(f"{row['map']}\nadv {row['advancement']:.2f} m", fontsize=7)
        ax_row[0].set_ylabel("traversable" if label else "not traversable", fontsize=8)
    fig.colorbar(im, ax=axes, shrink=0.8, label="height rel. pose (m)")
    fig.suptitle(
        "training patches: robot at + moving left to right (x: m ahead, y: m left)", fontsize=9
    )
    save_figure(fig, path, dpi=110)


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
