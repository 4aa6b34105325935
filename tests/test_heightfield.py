"""The simulator sees exactly the array: ray tests against the heights, tiles included."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from krocktrav.world import heightfield as hf
from krocktrav.world import spec, terrain
from krocktrav.world.heightmap import Heightmap

TOL_M = 1e-3  # the agreement the library promises


@pytest.fixture
def client():
    c = BulletClient(pybullet.DIRECT)
    yield c
    c.disconnect()


def ray_heights(client, x, y, z_top: float, z_bottom: float) -> np.ndarray:
    """World z where vertical rays at (x, y) first hit anything (NaN where they miss): how
    these tests see what the simulator sees (the pipeline itself never casts rays)."""
    x, y = np.ravel(x), np.ravel(y)
    out = np.full(x.shape, np.nan)
    batch = 16384  # rayTestBatch takes at most this many rays per call
    for s in range(0, x.size, batch):
        xs, ys = x[s : s + batch], y[s : s + batch]
        frm = np.stack([xs, ys, np.full_like(xs, z_top)], 1).tolist()
        to = np.stack([xs, ys, np.full_like(xs, z_bottom)], 1).tolist()
        hits = client.rayTestBatch(frm, to)
        out[s : s + batch] = [hit[3][2] if hit[0] >= 0 else np.nan for hit in hits]
    return out


def ray_errors(client, hm: Heightmap, n: int = 3000, seed: int = 0) -> tuple[float, float]:
    """Max |ray z - expected| at random sample nodes and at random points between them.

    Rays stay strictly inside the map: a ray exactly on the outer edge misses.
    """
    rng = np.random.default_rng(seed)
    ny, nx = hm.heights.shape
    h = hm.heights
    top, bottom = float(h.max()) + 1, float(h.min()) - 1
    i, j = rng.integers(1, nx - 1, n), rng.integers(1, ny - 1, n)
    z = ray_heights(
        client, hm.origin[0] + i * hm.resolution, hm.origin[1] + j * hm.resolution, top, bottom
    )
    assert not np.isnan(z).any(), f"{np.isnan(z).sum()} rays at nodes missed"
    node_err = float(np.abs(z - h[j, i]).max())
    c, r = rng.uniform(0.01, nx - 1.01, n), rng.uniform(0.01, ny - 1.01, n)
    x, y = hm.origin[0] + c * hm.resolution, hm.origin[1] + r * hm.resolution
    z = ray_heights(client, x, y, top, bottom)
    assert not np.isnan(z).any(), f"{np.isnan(z).sum()} rays between nodes missed"
    return node_err, float(np.abs(z - hf.surface_height(hm, x, y)).max())


CASES = {
    "odd": ((31, 51), 0.02, (0.0, 0.0), (0.0, 0.3)),
    "even": ((40, 60), 0.05, (-1.0, 2.0), (0.0, 0.3)),
    "non_square_tall": ((90, 23), 0.02, (0.0, 0.0), (-0.2, 0.2)),
    "min_not_zero": ((41, 70), 0.02, (3.0, -4.0), (5.2, 5.6)),
    "all_negative": ((33, 34), 0.03, (0.0, 0.0), (-2.0, -1.5)),
}


@pytest.mark.parametrize("case", CASES)
def test_rays_see_the_array(client, case):
    shape, res, origin, (lo, hi) = CASES[case]
    h = np.random.default_rng(1).uniform(lo, hi, shape).astype(np.float32)
    hm = Heightmap(h, res, origin)
    assert isinstance(hf.add_heightfield(client, hm), int)
    node_err, between_err = ray_errors(client, hm)
    assert node_err <= TOL_M and between_err <= TOL_M, (node_err, between_err)


def test_constant_map_off_zero(client):
    hm = Heightmap(np.full((30, 20), 1.5, np.float32), 0.02)
    hf.add_heightfield(client, hm)
    assert max(ray_errors(client, hm)) <= TOL_M


def test_bullet_triangulation_is_not_bilinear(client):
    """The check can fail: bilinear interpolation is not what Bullet builds."""
    h = np.zeros((3, 3), np.float32)
    h[1, 1] = 1.0  # a spike at the shared corner of four cells
    hm = Heightmap(h, 1.0)
    hf.add_heightfield(client, hm)
    # In the cells whose diagonal does not touch the spike the surface stays at 0 m;
    # bilinear interpolation gives 0.45^2 = 0.2025 m there.
    x, y = np.array([0.45, 1.55]), np.array([0.45, 1.55])
    z = ray_heights(client, x, y, 2, -1)
    assert np.allclose(z, hf.surface_height(hm, x, y), atol=1e-6)
    assert np.allclose(z, 0.0, atol=1e-6) and np.allclose(hm.height_at(x, y), 0.2025)


def test_a_real_map_from_the_library(client):
    hm = terrain.generate(spec.catalog("maps")["train_bars_03"].spec_path)  # 601 x 401
    hf.add_heightfield(client, hm)
    assert max(ray_errors(client, hm, n=4000)) <= TOL_M


def test_tiles_cover_the_map_and_keep_under_the_limit():
    for shape, limit in [((61, 47), 600), ((1601, 1601), hf.MAX_SAMPLES), ((10, 4000), 5000)]:
        tiles = hf.tile_ranges(shape, limit)
        covered = np.zeros(shape, int)
        for rows, cols in tiles:
            n = (rows.stop - rows.start) * (cols.stop - cols.start)
            assert n <= limit
            covered[rows, cols] += 1
        assert covered.min() >= 1
    assert len(hf.tile_ranges((1601, 1601))) == 2
    assert len(hf.tile_ranges((501, 501))) == 1
    with pytest.raises(ValueError, match="limit"):
        hf.tile_ranges((10, 10), hf.MAX_SAMPLES + 1)


def test_tiled_small_map_matches_including_seams(client):
    h = np.random.default_rng(2).uniform(-1.0, 0.5, (61, 47)).astype(np.float32)
    hm = Heightmap(h, 0.03, (0.5, 0.5))
    ids = hf.add_heightfield_tiles(client, hm, max_samples=600)
    assert len(ids) > 4 and ids == list(range(ids[0], ids[0] + len(ids)))
    assert max(ray_errors(client, hm, n=4000)) <= TOL_M
    # Every node on a tile seam (not only random ones) is hit at its height.
    seams_r = sorted({s.start for s, _ in hf.tile_ranges(h.shape, 600)} - {0})
    seams_c = sorted({s.start for _, s in hf.tile_ranges(h.shape, 600)} - {0})
    jj, ii = np.meshgrid(np.arange(1, 60), np.array(seams_c), indexing="ij")
    jr, ir = np.meshgrid(np.array(seams_r), np.arange(1, 46), indexing="ij")
    j, i = np.concatenate([jj.ravel(), jr.ravel()]), np.concatenate([ii.ravel(), ir.ravel()])
    z = ray_heights(client, 0.5 + i * 0.03, 0.5 + j * 0.03, 2, -2)
    assert np.abs(z - h[j, i]).max() <= TOL_M


def test_32_m_map_at_2_cm_is_tiled_not_corrupted(client):
    """1601 x 1601 = 2.56 M samples: over PyBullet's limit, so never passed whole."""
    h = np.random.default_rng(3).uniform(0.1, 0.4, (1601, 1601)).astype(np.float32)
    hm = Heightmap(h, 0.02, (-16.0, -16.0))
    ids = hf.add_heightfield_tiles(client, hm)
    assert len(ids) == 2
    assert max(ray_errors(client, hm, n=5000)) <= TOL_M


def test_one_tile_over_the_limit_is_refused(client):
    big = np.zeros((1449, 1449), np.float64)  # 2,099,601 samples
    with pytest.raises(ValueError, match="2097152"):
        hf._add_one(client, big, 0.02, 0.0, 0.0, 1.0)


def test_friction_is_set_on_every_tile(client):
    hm = Heightmap(np.zeros((40, 40), np.float32), 0.02)
    for body in hf.add_heightfield_tiles(client, hm, lateral_friction=0.7, max_samples=500):
        assert client.getDynamicsInfo(body, -1)[1] == pytest.approx(0.7)
