"""Spawns of a second campaign round where a first-round model is uncertain (active
sampling, config `second_round`, docs/learning.md).

The first round's model maps every training map (its oriented traversability maps:
probability per place and heading). A pose's uncertainty is the mean binary entropy of
that probability over the straight line `ahead_m` ahead of it, the first steps an episode
started there walks; spawns are drawn uniformly among the `top_fraction` most uncertain
poses, jittered within their grid cell and heading bin, so that the round adds runs where
the model knows least rather than where it already agrees with the simulator.
"""

from __future__ import annotations

import numpy as np

from krocktrav.errors import DataError
from krocktrav.use.oriented_maps import OrientedMaps
from krocktrav.world.heightmap import Heightmap

# The keys of config `second_round` a job drawn where a model is uncertain reads (its seeds
# say which jobs exist; its model is the job's input file): its params and its record.
DRAW_KEYS = ("top_fraction", "ahead_m")


def entropy_bits(p: np.ndarray) -> np.ndarray:
    """Binary entropy (bits) of probabilities: 1 at 0.5, 0 at 0 and 1, NaN where p is."""
    p = np.clip(np.asarray(p, np.float64), 1e-12, 1 - 1e-12)
    return -(p * np.log2(p) + (1 - p) * np.log2(1 - p))


def path_uncertainty(maps: OrientedMaps, ahead_m: float) -> np.ndarray:
    """(K, ny, nx) mean entropy of each pose's heading over the grid points on the straight
    line from it to `ahead_m` ahead (one a grid spacing); NaN where one of them is unknown
    or off the grid."""
    h = entropy_bits(maps.probs)
    _, ny, nx = h.shape
    d = maps.spacing_m
    steps = np.arange(0.0, ahead_m + 1e-9, d)
    pad = int(np.ceil(ahead_m / d)) + 1
    out = np.empty_like(h)
    for k, yaw in enumerate(maps.headings_rad):
        padded = np.pad(h[k], pad, constant_values=np.nan)
        # Grid offsets of the line's points (rows follow y, columns x).
        di = np.rint(steps * np.sin(yaw) / d).astype(int)
        dj = np.rint(steps * np.cos(yaw) / d).astype(int)
        acc = np.zeros((ny, nx))
        for a, b in zip(di, dj, strict=True):
            acc += padded[pad + a : pad + a + ny, pad + b : pad + b + nx]
        out[k] = acc / len(steps)
    return out


def uncertain_spawns(
    rng: np.random.Generator,
    hm: Heightmap,
    maps: OrientedMaps,
    n: int,
    margin_m: float,
    top_fraction: float,
    ahead_m: float,
    source: str = "acquisition maps",
) -> np.ndarray:
    """(n, 3) spawn poses x, y, yaw drawn uniformly among the `top_fraction` of the map's
    poses (grid points at least `margin_m` from the edge, times headings) whose
    `path_uncertainty` is highest; `source` names the maps in errors."""
    score = path_uncertainty(maps, ahead_m)
    gx, gy = np.meshgrid(maps.xs, maps.ys)
    inside = hm.distance_to_edge(gx, gy) >= margin_m
    ok = np.isfinite(score) & inside[None]
    if not ok.any():
        raise DataError(
            f"{source}: no pose at least {margin_m} m from the edge of "
            f"{hm.meta.get('spec', 'the map')} has a known uncertainty over {ahead_m} m ahead"
        )
    threshold = np.quantile(score[ok], 1.0 - top_fraction)
    k, r, c = np.nonzero(ok & (score >= threshold))
    pick = rng.integers(0, len(k), n)
    d, bin_rad = maps.spacing_m, 2 * np.pi / len(maps.headings_rad)
    xmin, xmax, ymin, ymax = hm.bounds
    x = np.clip(maps.xs[c[pick]] + rng.uniform(-0.5, 0.5, n) * d, xmin + margin_m, xmax - margin_m)
    y = np.clip(maps.ys[r[pick]] + rng.uniform(-0.5, 0.5, n) * d, ymin + margin_m, ymax - margin_m)
    yaw = maps.headings_rad[k[pick]] + rng.uniform(-0.5, 0.5, n) * bin_rad
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    return np.stack([x, y, yaw], axis=1)


def summary(maps: OrientedMaps, spawns: np.ndarray, ahead_m: float) -> dict:
    """The uncertainty of the spawns against the map's (the job's record: how far the
    draw moved towards what the model does not know)."""
    score = path_uncertainty(maps, ahead_m)
    r, c = maps.cell(spawns[:, 0], spawns[:, 1])
    k = maps.heading_index(spawns[:, 2])
    ny, nx = score.shape[1:]
    at = score[k, np.clip(r, 0, ny - 1), np.clip(c, 0, nx - 1)]
    finite = score[np.isfinite(score)]
    return {
        "map_mean_bits": float(finite.mean()) if finite.size else None,
        "spawn_mean_bits": float(np.nanmean(at)) if np.isfinite(at).any() else None,
    }
