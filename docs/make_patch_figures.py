"""The two figures of docs/patches.md, from the real geometry and real cuts.

    .venv/bin/python docs/make_patch_figures.py

docs/img/patch_layout.png: the patch around the Krock footprint (the whole body over a
gait cycle, measured by driving the model; calibrated reach).
docs/img/patch_wall_check.png: a map with a 20 cm wall 0.75 m ahead of the robot and a
4 cm one under its legs, cut with patches.cut for windows of 1, 2 and 3 s: the far wall
enters as the window (and so the reach) grows; the near one is always inside. The reach
per window is the calibration's p99 flat-ground advancement
(results/small/calibration.json when present, else the reference 0.35 m/s).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from krocktrav.data.patches import cut, geometry  # noqa: E402
from krocktrav.sim.body import body_geometry, gait_footprint  # noqa: E402
from krocktrav.world.heightmap import Heightmap  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"
CALIBRATION = ROOT / "results" / "small" / "calibration.json"
RES = 0.02
FAR_M, FAR_H = 0.75, 0.20  # ahead of the pose
NEAR_M, NEAR_H = -0.20, 0.04  # behind the pose: under the hind legs


def reaches() -> tuple[dict[int, float], str]:
    """p99 flat-ground advancement per window (s -> m)."""
    if CALIBRATION.exists():
        w = json.loads(CALIBRATION.read_text())["windows"]
        return {k: w[str(k)]["p99_m"] for k in (1, 2, 3)}, "calibration (results/small)"
    return {k: 0.35 * k for k in (1, 2, 3)}, "reference speed 0.35 m/s"


def wall_map() -> tuple[Heightmap, tuple[float, float]]:
    h = np.zeros((201, 301), np.float32)
    xs = np.arange(301) * RES
    pose = (2.0, 2.0)
    h[:, np.abs(xs - (pose[0] + FAR_M)) < 0.03] = FAR_H
    h[:, np.abs(xs - (pose[0] + NEAR_M)) < 0.03] = NEAR_H
    return Heightmap(h, RES), pose


def layout(fp: dict, body: dict, reach: float, window_s: float, source: str) -> None:
    geo = geometry(fp, {"max_advancement_m": reach}, RES)
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    x0, x1 = -geo.behind_m, geo.ahead_m
    hw = geo.half_width_m
    ax.add_patch(mpatches.Rectangle((x0, -hw), x1 - x0, 2 * hw, fill=False, lw=1.5))
    head, tail = fp["ahead_m"], fp["behind_m"]
    ax.add_patch(
        mpatches.Rectangle(
            (-tail, -fp["right_m"]),
            tail + head,
            fp["left_m"] + fp["right_m"],
            color="tab:green",
            alpha=0.25,
            label="whole body over a gait cycle (every link, legs and feet)",
        )
    )
    bw, btail = body["body_width_m"], body["tail_offset_m"]
    ax.add_patch(
        mpatches.Rectangle(
            (-btail, -bw / 2),
            btail + body["head_offset_m"],
            bw,
            color="tab:green",
            alpha=0.6,
            label="girdles, trunk and head at rest",
        )
    )
    ax.add_patch(
        mpatches.Rectangle(
            (head, -bw / 2),
            reach,
            bw,
            color="tab:orange",
            alpha=0.35,
            label=f"calibrated max advancement {reach:.2f} m",
        )
    )
    ax.plot(0, 0, "r+", ms=14, mew=2, label="pose (front girdle): height reference")
    ax.annotate(
        "",
        xy=(x1 - 0.05, hw * 0.75),
        xytext=(x1 - 0.35, hw * 0.75),
        arrowprops={"arrowstyle": "->", "lw": 2},
    )
    ax.text(x1 - 0.2, hw * 0.8, "heading", ha="center", va="bottom")
    y = -hw - 0.08
    for a, b, txt, above in (
        (
            x0,
            0,
            f"behind {geo.behind_m:.2f} m\n(hind feet: {fp['behind_m']:.3f} m)",
            False,
        ),
        (0, head, f"front {head:.3f} m", True),
        (head, x1, f"max advancement {reach:.2f} m\n(p99 flat ground, {window_s:g} s)", False),
    ):
        ax.annotate("", xy=(a, y), xytext=(b, y), arrowprops={"arrowstyle": "<->"})
        ax.text(
            (a + b) / 2,
            y + (0.02 if above else -0.04),
            txt,
            ha="center",
            va="bottom" if above else "top",
            fontsize=8,
        )
    ax.text(x0 + 0.02, hw - 0.03, "row 0 = robot's left", va="top", fontsize=8)
    ax.text(x0 + 0.02, -hw + 0.03, f"col 0 = {geo.behind_m:.2f} m behind", fontsize=8)
    ax.set_title(
        f"patch {geo.pixels} x {geo.pixels} px at {RES} m/px "
        f"(pose at row {geo.pose_row}, col {geo.pose_col}); {source}",
        fontsize=9,
    )
    ax.set_xlim(x0 - 0.1, x1 + 0.1)
    ax.set_ylim(-hw - 0.4, hw + 0.12)
    ax.set_aspect("equal")
    ax.set_xlabel("metres along the heading")
    ax.set_ylabel("metres to the robot's left")
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 0.3), fontsize=7)
    fig.tight_layout()
    fig.savefig(IMG / "patch_layout.png", dpi=110)
    plt.close(fig)


def wall_check(robot: dict, reach: dict[int, float], source: str) -> None:
    """`robot`: the footprint (behind_m, ahead_m, left_m, right_m)."""
    hm, pose = wall_map()
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.2), gridspec_kw={"height_ratios": [3, 1.3]})
    for j, (w, r) in enumerate(reach.items()):
        geo = geometry(robot, {"max_advancement_m": r}, RES)
        p, _ = cut(hm, [pose[0]], [pose[1]], [0.0], geo)  # the real cutter
        s = geo.offsets()[0][geo.pose_row]
        mid = p[0, geo.pose_row]
        far_in = bool(mid[np.abs(s - FAR_M) < 0.03].max(initial=0) > FAR_H - 0.01)
        near_in = bool(mid[np.abs(s - NEAR_M) < 0.03].max(initial=0) > NEAR_H - 0.005)
        if not near_in or far_in != (r + robot["ahead_m"] > FAR_M + 0.03):
            raise AssertionError(f"wall check failed for {w} s: near {near_in}, far {far_in}")
        ax = axes[0, j]
        hw = geo.half_width_m
        ax.imshow(
            p[0],
            cmap="viridis",
            vmin=0,
            vmax=FAR_H,
            extent=(-geo.behind_m - RES / 2, geo.ahead_m + RES / 2, -hw - RES / 2, hw + RES / 2),
        )
        ax.plot(0, 0, "r+", ms=10, mew=2)
        ax.set_xlim(-0.45, 1.35)
        ax.set_ylim(-0.85, 0.85)
        ax.set_title(
            f"window {w} s: reach {r:.2f} m, {geo.pixels} px\n"
            f"far wall {'inside' if far_in else 'outside'}, near wall inside",
            fontsize=9,
        )
        ax.set_xlabel("m ahead")
        axes[1, j].plot(s, mid, "k-")
        axes[1, j].axvline(FAR_M, color="tab:red", ls=":", lw=1)
        axes[1, j].axvline(NEAR_M, color="tab:blue", ls=":", lw=1)
        axes[1, j].set_xlim(-0.45, 1.35)
        axes[1, j].set_ylim(-0.02, FAR_H + 0.03)
        axes[1, j].set_xlabel("m ahead (centre row)")
    axes[0, 0].set_ylabel("m left")
    axes[1, 0].set_ylabel("height rel. pose (m)")
    fig.suptitle(
        f"wall check: {FAR_H * 100:.0f} cm wall {FAR_M} m ahead, {NEAR_H * 100:.0f} cm "
        f"wall {-NEAR_M} m behind the pose (under the legs); reach from {source}",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(IMG / "patch_wall_check.png", dpi=110)
    plt.close(fig)


def main() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    fp = gait_footprint()
    reach, source = reaches()
    layout(fp, body_geometry(), reach[2], 2, source)  # the configured (reference) 2 s window
    wall_check(fp, reach, source)
    print(f"wrote {IMG / 'patch_layout.png'} and {IMG / 'patch_wall_check.png'}")


if __name__ == "__main__":
    main()
