"""Pictures of maps: hillshade, the tinted preview of each map and the contact sheet."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import atomic_path
from krocktrav.world.heightmap import Heightmap

NODATA_BGR = (217, 89, 69)  # no-data cells in previews: one blue, outside the tint


def hillshade(hm: Heightmap, azimuth_deg: float = 315.0, altitude_deg: float = 45.0) -> np.ndarray:
    """uint8 shaded relief, north (+y) up, for previews (matplotlib's LightSource, true
    vertical scale: the map's own resolution in x and y)."""
    from matplotlib.colors import LightSource

    north_up = hm.heights[::-1].astype(np.float64)
    shade = LightSource(azdeg=azimuth_deg, altdeg=altitude_deg).hillshade(
        north_up, dx=hm.resolution, dy=hm.resolution
    )
    return (np.clip(shade, 0, 1) * 255).astype(np.uint8)


def preview_image(hm: Heightmap) -> np.ndarray:
    """BGR hillshade tinted by height (low blue, high yellow), north up."""
    h = hm.heights
    span = float(h.max() - h.min())
    norm = ((h - h.min()) / span * 255).astype(np.uint8) if span > 0 else np.zeros_like(h, np.uint8)
    tint = cv2.applyColorMap(norm[::-1], cv2.COLORMAP_VIRIDIS).astype(np.float32)
    shade = hillshade(hm).astype(np.float32)[..., None] / 255.0
    img = np.clip(tint * (0.35 + 0.65 * shade), 0, 255).astype(np.uint8)
    if hm.nodata is not None:
        img[hm.nodata[::-1]] = NODATA_BGR
    return img


def write_png(path: str | os.PathLike, img: np.ndarray) -> None:
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise OSError(f"could not encode {path}")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.tobytes())


def contact_sheet(inputs: list[str], out: str, thumb_px: int = 220, columns: int = 0) -> None:
    """One PNG of every map's preview, labelled with its name, size and height range."""
    if not inputs:
        raise DataError("contact sheet: no input maps")
    columns = columns or min(len(inputs), 8)
    label_h = 34
    tiles = []
    for path in inputs:
        hm = Heightmap.load(path, mmap=True)
        img = preview_image(hm)
        s = thumb_px / max(img.shape[:2])
        img = cv2.resize(
            img,
            (max(1, round(img.shape[1] * s)), max(1, round(img.shape[0] * s))),
            interpolation=cv2.INTER_AREA,
        )
        tile = np.full((thumb_px + label_h, thumb_px, 3), 255, np.uint8)
        tile[: img.shape[0], : img.shape[1]] = img
        sx, sy = hm.size_m
        lines = [
            Path(path).stem,
            f"{sx:.3g}x{sy:.3g} m  {hm.heights.min():.2f}..{hm.heights.max():.2f} m",
        ]
        for k, text in enumerate(lines):
            cv2.putText(
                tile,
                text,
                (2, thumb_px + 13 + 15 * k),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.38,
                (0, 0, 0),
                1,
                cv2.LINE_AA,
            )
        tiles.append(tile)
    rows = -(-len(tiles) // columns)
    blank = np.full_like(tiles[0], 255)
    tiles += [blank] * (rows * columns - len(tiles))
    pad = 4
    tiles = [
        cv2.copyMakeBorder(t, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=(255,) * 3)
        for t in tiles
    ]
    sheet = np.vstack([np.hstack(tiles[r * columns : (r + 1) * columns]) for r in range(rows)])
    write_png(out, sheet)
