"""No-data in imported DEMs: masked, filled for the simulator, avoided by spawns, flagged
on patches, left out of every split (counted in the card), unknown on maps."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pandas as pd
import pytest
import yaml

from krocktrav.errors import SpecError
from krocktrav.world import terrain
from krocktrav.world.heightmap import Heightmap

FRAME, HOLE_AT, HOLE_R = 6, (70, 90), 9  # px of the file: border width, hole centre, radius


def _png(tmp_path, shape=(130, 170)) -> tuple[np.ndarray, np.ndarray]:
    """A 16-bit PNG DEM (0.02 m/px) with a no-data frame and a round hole, value 0."""
    ny, nx = shape
    yy, xx = np.mgrid[0:ny, 0:nx]
    img = 20000 + 15000 * np.sin(xx / 17.0) * np.cos(yy / 23.0) + 40 * xx
    hole = (yy - HOLE_AT[0]) ** 2 + (xx - HOLE_AT[1]) ** 2 <= HOLE_R**2
    frame = np.zeros(shape, bool)
    frame[:FRAME], frame[-FRAME:], frame[:, :FRAME], frame[:, -FRAME:] = True, True, True, True
    img = np.where(hole | frame, 0, img).astype(np.uint16)
    cv2.imwrite(str(tmp_path / "dem.png"), img)
    return img, hole | frame


def _spec(tmp_path, resolution=0.02, name="dem.yaml", **params) -> str:
    spec = {
        "family": "import",
        "seed": 0,
        "resolution_m": resolution,
        "params": {
            "file": "dem.png",
            "height_scale_m": 2.0,
            "file_resolution_m": 0.02,
            "nodata": 0,
            **params,
        },
    }
    (tmp_path / name).write_text(yaml.safe_dump(spec))
    return str(tmp_path / name)


def test_png_nodata_frame_and_hole_are_masked_filled_and_saved(tmp_path):
    img, bad = _png(tmp_path)
    hm = terrain.generate(_spec(tmp_path))
    # Same grid as the file (north-up PNG, south-up map): the mask is the file's no-data.
    assert np.array_equal(hm.nodata, bad[::-1])
    assert np.isfinite(hm.heights).all()
    good = ~bad[::-1]
    expect = img[::-1].astype(np.float64) / 65535 * 2.0
    assert np.allclose(hm.heights[good], expect[good], atol=1e-5)
    # Filled by inpainting from the valid neighbours: the hole lies within the heights
    # around it, not at the sentinel (0 m) and not flat at one neighbour's value.
    hole = np.zeros_like(bad)
    hole[
        HOLE_AT[0] - HOLE_R : HOLE_AT[0] + HOLE_R + 1, HOLE_AT[1] - HOLE_R : HOLE_AT[1] + HOLE_R + 1
    ] = True
    hole = (hole & bad)[::-1]
    ring = cv2.dilate(hole.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & good
    lo, hi = expect[ring].min(), expect[ring].max()
    assert lo - 0.01 <= hm.heights[hole].min() and hm.heights[hole].max() <= hi + 0.01
    assert np.ptp(hm.heights[hole]) > 0.005
    # Saved beside the heights; loaded on request.
    terrain.build(
        _spec(tmp_path), 1.0, str(tmp_path / "out" / "dem.npy"), str(tmp_path / "out" / "dem.png")
    )
    assert np.array_equal(np.load(tmp_path / "out" / "dem.nodata.npy"), bad[::-1])
    side = json.loads((tmp_path / "out" / "dem.json").read_text())
    assert side["nodata_cells"] == int(bad.sum())
    again = Heightmap.load(tmp_path / "out" / "dem.npy", nodata=True)
    assert np.array_equal(again.nodata, bad[::-1])
    assert Heightmap.load(tmp_path / "out" / "dem.npy").nodata is None
    # The preview shows no-data in its own colour.
    preview = cv2.imread(str(tmp_path / "out" / "dem.png"))
    assert (preview[bad] == preview[bad][0]).all() and not (preview[~bad] == preview[bad][0]).all(
        -1
    ).any()


def test_nodata_follows_resampling(tmp_path):
    """At another resolution a map sample is no-data when its interpolation draws on a
    no-data cell of the file: the frame and the hole, grown by at most 2 file cells (the
    anti-aliasing blur and the interpolation), never shrunk."""
    _, bad = _png(tmp_path)
    for resolution, scale in ((0.03, 1.5), (0.015, 0.75)):  # shrink, then enlarge
        hm = terrain.generate(_spec(tmp_path, resolution=resolution))
        ny, nx = hm.shape
        # Map sample (r, c) sits at file pixel (scale r, scale c) from the south-west corner.
        rows, cols = np.mgrid[0:ny, 0:nx] * scale
        file_bad = bad[::-1]
        near = np.zeros((ny, nx), bool)
        for dr in range(-2, 4):
            for dc in range(-2, 4):
                r = np.clip(np.floor(rows).astype(int) + dr, 0, file_bad.shape[0] - 1)
                c = np.clip(np.floor(cols).astype(int) + dc, 0, file_bad.shape[1] - 1)
                near |= file_bad[r, c]
        on_bad = file_bad[
            np.rint(rows).astype(int).clip(0, 129), np.rint(cols).astype(int).clip(0, 169)
        ]
        assert hm.nodata[on_bad].all()  # every sample on no-data is masked
        assert not hm.nodata[~near].any()  # and nothing far from it
        assert 0 < hm.nodata.mean() < 0.5


def test_nan_and_geotiff_tags_are_nodata_infinite_and_all_nodata_are_refused(tmp_path):
    import tifffile

    h = np.random.default_rng(0).uniform(0, 0.2, (20, 30)).astype(np.float32)
    h[5:8, 10:14] = np.nan
    np.save(tmp_path / "nan.npy", h)
    spec = {"family": "import", "seed": 0, "resolution_m": 0.05}
    (tmp_path / "a.yaml").write_text(
        yaml.safe_dump({**spec, "params": {"file": "nan.npy", "file_resolution_m": 0.05}})
    )
    hm = terrain.generate(tmp_path / "a.yaml")
    assert np.array_equal(hm.nodata, np.isnan(h)) and np.isfinite(hm.heights).all()
    t = np.where(np.isnan(h), -9999.0, h).astype(np.float32)
    tifffile.imwrite(tmp_path / "dem.tif", t, extratags=[(42113, "s", 0, "-9999", False)])
    (tmp_path / "b.yaml").write_text(
        yaml.safe_dump({**spec, "params": {"file": "dem.tif", "file_resolution_m": 0.05}})
    )
    assert np.array_equal(terrain.generate(tmp_path / "b.yaml").nodata, np.isnan(h)[::-1])
    h[0, 0] = np.inf
    np.save(tmp_path / "inf.npy", h)
    (tmp_path / "c.yaml").write_text(
        yaml.safe_dump({**spec, "params": {"file": "inf.npy", "file_resolution_m": 0.05}})
    )
    with pytest.raises(SpecError, match=r"c\.yaml.*params\.file.*infinite"):
        terrain.generate(tmp_path / "c.yaml")
    np.save(tmp_path / "none.npy", np.full((10, 10), -1.0, np.float32))
    (tmp_path / "d.yaml").write_text(
        yaml.safe_dump(
            {**spec, "params": {"file": "none.npy", "file_resolution_m": 0.05, "nodata": -1}}
        )
    )
    with pytest.raises(SpecError, match=r"d\.yaml.*params\.nodata.*every"):
        terrain.generate(tmp_path / "d.yaml")


def test_spawns_avoid_nodata(tmp_path):
    from krocktrav.sim.simulate import spawn_poses

    _png(tmp_path)
    hm = terrain.generate(_spec(tmp_path))
    dist = cv2.distanceTransform((~hm.nodata).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    for strategy in ("random", "flat"):
        poses = spawn_poses(
            np.random.default_rng(1), hm, 200, 0.1, strategy, footprint_m=0.5, flat_tolerance_m=1
        )
        c, r = hm.to_pixel(poses[:, 0], poses[:, 1])
        d = dist[np.rint(r).astype(int), np.rint(c).astype(int)] * hm.resolution
        assert d.min() >= 0.5 - hm.resolution, strategy


def _touches_oracle(hm, x, y, yaw, geo) -> np.ndarray:
    """One pose at a time: does a patch pixel's bilinear support hold a no-data sample?
    (A coordinate within 1e-6 px of a sample counts the cells on both sides.)"""
    S, L = geo.offsets()
    ny, nx = hm.shape
    out = []
    for xi, yi, ti in zip(x, y, yaw, strict=True):
        c, r = hm.to_pixel(
            xi + S * np.cos(ti) - L * np.sin(ti), yi + S * np.sin(ti) + L * np.cos(ti)
        )
        hit = np.zeros(c.shape, bool)
        lo_c, hi_c = np.floor(c - 1e-6).astype(int), np.floor(c + 1e-6).astype(int) + 1
        lo_r, hi_r = np.floor(r - 1e-6).astype(int), np.floor(r + 1e-6).astype(int) + 1
        for dc in range(0, 3):
            for dr in range(0, 3):
                cc, rr = lo_c + dc, lo_r + dr
                use = (cc <= hi_c) & (rr <= hi_r)
                hit |= use & hm.nodata[np.clip(rr, 0, ny - 1), np.clip(cc, 0, nx - 1)]
        out.append(bool(hit.any()))
    return np.array(out)


def _patch_folder(tmp_path, hm, name="dem"):
    """Patches of 6 runs of poses over the map, cut by patches.run (labels by a threshold)."""
    from krocktrav.data import patches

    rng = np.random.default_rng(3)
    n = 240
    x0, x1, y0, y1 = hm.bounds
    df = pd.DataFrame(
        {
            "map": name,
            "seed": 0,
            "episode": np.repeat(np.arange(6), n // 6).astype(np.int32),
            "t": np.tile(np.arange(n // 6) * 0.1, 6) + 1.0,
            "x": rng.uniform(x0 + 0.2, x1 - 0.2, n),
            "y": rng.uniform(y0 + 0.2, y1 - 0.2, n),
            "yaw": rng.uniform(-np.pi, np.pi, n),
            "advancement": rng.uniform(-0.1, 0.7, n),
            "failure": np.zeros(n, bool),
        }
    )
    df["heading"] = df["yaw"]
    df.to_parquet(tmp_path / "adv.parquet")
    (tmp_path / "cal.json").write_text(
        json.dumps(
            {
                "window_s": 2.0,
                "mean_advancement_m": 0.6,
                "max_advancement_m": 0.7,
                "steady_start_s": 1.0,
                "heading_window_s": 1.25,
                "footprint": {"behind_m": 0.36, "ahead_m": 0.14, "left_m": 0.3, "right_m": 0.3},
            }
        )
    )
    hm.save(tmp_path / "terrain" / f"{name}.npy")
    cfg = {
        "patches": {
            "rate_hz": 100,
            "threshold_m": None,
            "threshold_fraction": 0.28,
            "fill_m": 0.0,
            "resolution_m": 0.02,
            "max_outside_fraction": 1.0,
        },
        "robot": {},
    }
    out = tmp_path / "patches" / name
    patches.run(
        cfg,
        str(tmp_path / "terrain" / f"{name}.npy"),
        [str(tmp_path / "adv.parquet")],
        str(tmp_path / "cal.json"),
        str(out),
    )
    return out


def test_patches_touching_nodata_are_flagged_and_left_out_of_every_split(tmp_path):
    from krocktrav.data import dataset, dataset_card, patches

    _png(tmp_path, shape=(260, 300))
    hm = terrain.generate(_spec(tmp_path))
    folder = _patch_folder(tmp_path, hm)
    samples = pd.read_parquet(folder / "samples.parquet")
    geo = patches.PatchGeometry(
        **{
            k: v
            for k, v in json.loads((folder / "geometry.json").read_text()).items()
            if k in ("resolution_m", "behind_m", "ahead_m", "pixels")
        }
    )
    flags = samples["touches_nodata"].to_numpy()
    oracle = _touches_oracle(hm, samples["x"], samples["y"], samples["yaw"], geo)
    assert np.array_equal(flags, oracle)
    assert 0 < flags.sum() < len(flags)  # both kinds: the test can fail
    # No split holds them; the card counts them.
    cfg = {"dataset": {"validation_by": "runs", "validation_fraction": 0.34, "seed": 0}}
    dataset.build(cfg, ["dem"], [], [str(folder)], str(tmp_path / "ds"))
    dataset.build_test_set(
        str(folder),
        str(tmp_path / "ds" / "geometry.json"),
        str(tmp_path / "ds" / "test_dem.parquet"),
    )
    for split in ("train", "validation", "test_dem"):
        s = pd.read_parquet(tmp_path / "ds" / f"{split}.parquet")
        assert len(s) and not s["touches_nodata"].any()
    test = pd.read_parquet(tmp_path / "ds" / "test_dem.parquet")
    assert len(test) == (~flags).sum()
    assert np.array_equal(test["index"], np.flatnonzero(~flags))  # rows still find their patch
    card = dataset_card.card(
        cfg,
        [str(tmp_path / "ds" / f"{s}.parquet") for s in ("train", "validation", "test_dem")],
        [str(folder)],
        str(tmp_path / "card"),
    )
    assert card["maps"]["dem"]["skipped"]["touching_nodata"] == int(flags.sum())
    assert "touching_nodata" in (tmp_path / "card" / "card.md").read_text()


def test_travmap_shows_nodata_as_unknown(tmp_path):
    """Poses whose patch touches the hole or the frame are unknown, by both paths."""
    import torch

    from krocktrav.data.patches import cut
    from krocktrav.learn import models, predictor
    from krocktrav.use import travmap

    _png(tmp_path, shape=(180, 200))
    hm = terrain.generate(_spec(tmp_path))
    geometry = {
        "pixels": 49,
        "resolution_m": 0.02,
        "behind_m": 0.3,
        "ahead_m": 0.66,
        "pose_row": 24,
        "pose_col": 15,
    }
    torch.manual_seed(0)
    net = models.build("onepass", 49).eval()
    torch.save(predictor.model_file("onepass", {}, geometry, 1.0, {}, net=net), tmp_path / "m.pt")
    pred = predictor.load(tmp_path / "m.pt")
    geo = travmap.geometry_of(pred)
    for method in ("one-pass", "patches"):
        tm = travmap.compute(hm, pred, 4, 4, method=method)
        for k, yaw in enumerate(tm.headings_rad):
            if method == "one-pass":
                x, y, _, _ = travmap.lattice_poses(hm, geo, yaw, 4, 4)
            else:
                gx, gy = travmap.grid_xy(hm, 4)
                x, y = np.meshgrid(gx, gy)
            x0, x1, y0, y1 = hm.bounds
            on = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
            _, outside = cut(hm, x[on], y[on], np.full(on.sum(), yaw), geo)
            touch = _touches_oracle(hm, x[on], y[on], np.full(on.sum(), yaw), geo)
            expect = np.zeros(x.shape, bool)
            expect[on] = (outside == 0) & ~touch
            assert np.array_equal(np.isfinite(tm.probability[k]), expect), (method, k)
            assert touch[outside == 0].any() and expect.any()
