"""Pictures of an oriented traversability map: the minimum over headings beside the
hillshade, a small multiple of 8 headings, one 3-D view, and an ensemble's spread. Unknown
is one colour (UNKNOWN) that the probability colour map never takes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from krocktrav.figures import pyplot, save_figure
from krocktrav.world.heightmap import Heightmap
from krocktrav.world.preview import hillshade

CMAP = "RdYlGn"  # 0 red (not traversable) .. 1 green (traversable)
UNKNOWN = (0.27, 0.35, 0.85, 1.0)  # blue: outside the colour map
_LABEL = "P(traversable)"


def _save(fig, path: Path, dpi: int = 110) -> None:
    save_figure(fig, path, dpi=dpi)


def _cmap():
    import matplotlib

    # with_extremes: a copy (set_bad on a copy is deprecated from matplotlib 3.11).
    return matplotlib.colormaps[CMAP].with_extremes(bad=UNKNOWN)


def _extents(hm: Heightmap, tm) -> tuple[tuple, tuple]:
    """imshow extents (x0, x1, y0, y1) of the map's samples and of the grid's cells."""
    xmin, xmax, ymin, ymax = hm.bounds
    half = hm.resolution / 2
    ny, nx = tm.probability.shape[1:]
    g, gh = tm.resolution_m, tm.resolution_m / 2
    ox, oy = tm.origin_m
    return (
        (xmin - half, xmax + half, ymin - half, ymax + half),
        (ox - gh, ox + (nx - 1) * g + gh, oy - gh, oy + (ny - 1) * g + gh),
    )


def _shade(hm: Heightmap, ax, ext) -> None:
    ax.imshow(hillshade(hm), cmap="gray", extent=ext, origin="upper", vmin=0, vmax=255)
    nodata = hm.nodata
    if nodata is not None and nodata.any():
        rgba = np.zeros((*nodata.shape, 4))
        rgba[nodata] = UNKNOWN
        ax.imshow(rgba, extent=ext, origin="lower", interpolation="nearest")


def _overlay(ax, values, ext, alpha=0.75):
    return ax.imshow(
        np.ma.masked_invalid(values),
        cmap=_cmap(),
        vmin=0,
        vmax=1,
        extent=ext,
        origin="lower",
        alpha=alpha,
        interpolation="nearest",
    )


def _unknown_patch():
    from matplotlib.patches import Patch

    return Patch(color=UNKNOWN, label="unknown (patch off the map or on no-data)")


def draw_minimum(hm: Heightmap, tm, name: str, path: Path) -> None:
    """Hillshade | minimum over headings on the hillshade, with a colour bar."""
    plt = pyplot()
    ext_map, ext_grid = _extents(hm, tm)
    sx, sy = hm.size_m
    w = 4.2 * sx / max(sx, sy)
    fig, axes = plt.subplots(1, 2, figsize=(2 * w + 1.6, 4.6), layout="constrained")
    _shade(hm, axes[0], ext_map)
    axes[0].set_title(f"{name}: hillshade", fontsize=9)
    _shade(hm, axes[1], ext_map)
    im = _overlay(axes[1], tm.minimum, ext_grid)
    k = len(tm.headings_rad)
    axes[1].set_title(f"minimum over {k} headings ({tm.method})", fontsize=9)
    for ax in axes:
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    fig.colorbar(im, ax=axes[1], shrink=0.8, label=_LABEL)
    fig.legend(handles=[_unknown_patch()], loc="lower center", fontsize=7, frameon=False)
    _save(fig, path)


def draw_headings(hm: Heightmap, tm, name: str, path: Path) -> None:
    """8 headings (or all if fewer), each on the hillshade, an arrow showing the heading."""
    plt = pyplot()
    k = len(tm.headings_rad)
    picks = sorted({round(i * k / 8) % k for i in range(min(8, k))})
    cols = min(4, len(picks))
    rows = -(-len(picks) // cols)
    ext_map, ext_grid = _extents(hm, tm)
    sx, sy = hm.size_m
    w = 2.6 * sx / max(sx, sy)
    fig, axes = plt.subplots(
        rows, cols, figsize=(cols * w + 1.2, rows * 2.6 + 0.6), squeeze=False, layout="constrained"
    )
    for ax in axes.flat[len(picks) :]:
        ax.axis("off")
    xc, yc = hm.centre
    for ax, h in zip(axes.flat, picks, strict=False):
        _shade(hm, ax, ext_map)
        im = _overlay(ax, tm.probability[h], ext_grid)
        yaw = tm.headings_rad[h]
        L = 0.2 * min(sx, sy)
        ax.annotate(
            "",
            xy=(xc + L * np.cos(yaw), yc + L * np.sin(yaw)),
            xytext=(xc, yc),
            arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5},
        )
        ax.set_title(f"heading {np.degrees(yaw):.0f} deg", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=axes, shrink=0.7, label=_LABEL)
    fig.suptitle(f"{name}: traversability by heading (arrow)", fontsize=9)
    _save(fig, path)


def draw_spread(hm: Heightmap, tm, spread_max: np.ndarray, name: str, path: Path) -> None:
    """Hillshade | the ensemble's largest spread over headings on it: where the members
    disagree, the map knows least."""
    plt = pyplot()
    import matplotlib

    ext_map, ext_grid = _extents(hm, tm)
    sx, sy = hm.size_m
    w = 4.2 * sx / max(sx, sy)
    fig, axes = plt.subplots(1, 2, figsize=(2 * w + 1.6, 4.6), layout="constrained")
    for ax in axes:
        _shade(hm, ax, ext_map)
        ax.set_xlabel("x (m)")
    cmap = matplotlib.colormaps["magma"].with_extremes(bad=UNKNOWN)
    top = float(np.nanmax(spread_max)) if np.isfinite(spread_max).any() else 1.0
    im = axes[1].imshow(
        np.ma.masked_invalid(spread_max),
        cmap=cmap,
        vmin=0,
        vmax=max(top, 1e-6),
        extent=ext_grid,
        origin="lower",
        alpha=0.8,
        interpolation="nearest",
    )
    axes[0].set_title(f"{name}: hillshade", fontsize=9)
    axes[1].set_title("ensemble spread, largest over headings", fontsize=9)
    axes[0].set_ylabel("y (m)")
    fig.colorbar(im, ax=axes[1], shrink=0.8, label="standard deviation of P(traversable)")
    fig.legend(handles=[_unknown_patch()], loc="lower center", fontsize=7, frameon=False)
    _save(fig, path)


def draw_view3d(hm: Heightmap, tm, name: str, path: Path, max_side: int = 160) -> None:
    """The terrain as a 3-D surface coloured by the minimum over headings."""
    plt = pyplot()
    s = tm.stride_px
    z = hm.heights[::s, ::s]
    vals = tm.minimum
    ny, nx = vals.shape
    z = z[:ny, :nx]
    k = max(1, -(-max(ny, nx) // max_side))
    z, vals = z[::k, ::k], vals[::k, ::k]
    x = tm.origin_m[0] + np.arange(0, nx, k) * tm.resolution_m
    y = tm.origin_m[1] + np.arange(0, ny, k) * tm.resolution_m
    X, Y = np.meshgrid(x, y)
    from matplotlib.colors import LightSource

    colours = _cmap()(np.ma.masked_invalid(vals))
    # Shaded by the relief (light from the north-west), so the shape reads in 3-D.
    colours[..., :3] = LightSource(315, 45).shade_rgb(colours[..., :3], z, fraction=0.6)
    fig = plt.figure(figsize=(6.4, 5.0))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(X, Y, z, facecolors=colours, rstride=1, cstride=1, linewidth=0, shade=False)
    sx, sy = hm.size_m
    relief = float(np.ptp(z)) or 1.0
    exaggeration = max(1.0, 0.25 * max(sx, sy) / relief)
    ax.set_box_aspect((sx, sy, relief * exaggeration))
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_title(
        f"{name}: minimum over headings, heights x{exaggeration:.1f} (blue: unknown)", fontsize=9
    )
    ax.view_init(elev=35, azim=-60)
    _save(fig, path)


def draw_all(hm: Heightmap, tm, name: str, out: Path, files: dict) -> None:
    draw_minimum(hm, tm, name, out / files["min_png"])
    draw_headings(hm, tm, name, out / files["headings_png"])
    draw_view3d(hm, tm, name, out / files["view3d_png"])
