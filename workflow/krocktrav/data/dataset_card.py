"""The dataset card of a study: what the splits hold (counts, balance, per map, the patch
geometry), card.json and card.md, the advancement histograms (advancement.png) and a
gallery of patches of each class (gallery.png)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.data.dataset import PatchSet, check_geometry, read_maps, split_stats
from krocktrav.errors import DataError
from krocktrav.figures import pyplot, save_figure
from krocktrav.files import atomic_path, read_parquet, write_json

GALLERY_PER_CLASS = 8


def _map_stats(s: pd.DataFrame, geo: dict, role: str) -> dict:
    adv = s["advancement"].to_numpy()
    out = s["outside_fraction"].to_numpy() if "outside_fraction" in s else np.zeros(len(s))
    stats = {k: v for k, v in split_stats(s).items() if k != "maps"}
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


def card(cfg: dict, split_parquets: list[str], patch_dirs: list[str], out_dir: str) -> dict:
    """The dataset card of a study: card.json, card.md, advancement.png and gallery.png,
    from its train / validation / test_<map> tables and every map's patch folder."""
    dcfg = cfg["dataset"]
    by_map, geos = read_maps(patch_dirs)
    shared = check_geometry(geos)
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
        "splits": {name: split_stats(s) for name, s in splits.items()},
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
