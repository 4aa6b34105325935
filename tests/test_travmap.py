"""Traversability maps: the one-pass network, its exactness against cutting and
classifying patches one by one, the patch path, unknown pixels and bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import torch

from krocktrav.learn import models, predictor


def _with_statistics(net: torch.nn.Module, pixels: int, seed: int = 0) -> torch.nn.Module:
    """A network with non-trivial BatchNorm statistics and weights, in eval mode."""
    g = torch.Generator().manual_seed(seed)
    net.train()
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=g))
        for _ in range(3):
            net(0.1 * torch.randn(32, 1, pixels, pixels, generator=g))
    return net.eval()


@pytest.mark.parametrize("pixels", [63, 65])  # both stem kernels (7 and 9 px)
def test_onepass_dense_logits_equal_patch_logits(pixels):
    """Over a non-square canvas, logit (i, j) of the dense pass is the logit of the patch
    whose top-left pixel is (4 i, 4 j), with the pose height subtracted as the cutter does."""
    net = _with_statistics(models.build("onepass", pixels), pixels)
    s = net.stride
    g = torch.Generator().manual_seed(1)
    canvas = 5.0 + 0.1 * torch.randn(1, 1, pixels + s * 6, pixels + s * 9, generator=g)
    with torch.no_grad():
        dense = net.dense_logits(canvas)
        assert dense.shape == (7, 10)
        patches = torch.stack(
            [
                canvas[0, :, s * i : s * i + pixels, s * j : s * j + pixels]
                - canvas[0, 0, s * i + pixels // 2, s * j + 20]
                for i in range(7)
                for j in range(10)
            ]
        )
        one_by_one = net(patches).reshape(7, 10)
    assert torch.allclose(dense, one_by_one, atol=1e-5), float((dense - one_by_one).abs().max())


def test_onepass_first_layer_ignores_height_offset_after_training():
    """The zero-sum kernels are a parametrisation: they stay zero-sum through optimiser
    steps, so a constant added to a patch never changes its logit."""
    pixels = 63
    net = models.build("onepass", pixels)
    opt = torch.optim.Adam(net.parameters(), lr=0.05)
    g = torch.Generator().manual_seed(2)
    x = torch.randn(16, 1, pixels, pixels, generator=g)
    for _ in range(3):
        loss = net(x).square().mean() + net(x + 3.0).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    w = net.body[0].weight
    assert torch.allclose(w.sum(dim=(1, 2, 3)), torch.zeros(w.shape[0]), atol=1e-6)
    assert w.abs().sum() > 0
    net.eval()
    with torch.no_grad():
        offsets = torch.linspace(-50, 50, 16)[:, None, None, None]
        assert torch.allclose(net(x), net(x + offsets), atol=1e-4)
    # The weights round-trip through a state dict (what a model file holds).
    again = models.build("onepass", pixels)
    again.load_state_dict(net.state_dict())
    with torch.no_grad():
        assert torch.equal(again.eval()(x), net(x))


def test_onepass_refuses_patches_too_small():
    with pytest.raises(ValueError, match="onepass"):
        models.build("onepass", 31)


# --------------------------------------------------------------------------- maps

GEOMETRY = {
    "pixels": 63,
    "resolution_m": 0.02,
    "behind_m": 0.38,
    "ahead_m": 0.86,
    "pose_row": 31,
    "pose_col": 19,
}


def _model_file(path, name="onepass", temperature=1.7, geometry=None, hm=None) -> str:
    """A model file as train writes it. With a map `hm`, the head is rescaled so that the
    logits of its patches spread over about +-3 (probabilities 0.05 .. 0.95)."""
    from krocktrav.data.patches import PatchGeometry, cut

    geometry = geometry or GEOMETRY
    pixels = geometry["pixels"]
    net = _with_statistics(models.build(name, pixels), pixels)
    if hm is not None:
        rng = np.random.default_rng(0)
        (x0, x1, y0, y1), n = hm.bounds, 500
        geo = PatchGeometry(*(geometry[k] for k in ("resolution_m", "behind_m", "ahead_m")), pixels)
        xs, ys, yaws = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(0, 6.3, n)
        with torch.no_grad():
            logits = net(models.to_input(cut(hm, xs, ys, yaws, geo)[0]))
            last = net.fc if name == "onepass" else net.fc[-1]
            scale = 3.0 * temperature / logits.std()
            last.weight.mul_(scale)
            last.bias.sub_(logits.mean()).mul_(scale)
    torch.save(predictor.model_file(name, {}, geometry, temperature, {}, net=net), path)
    return str(path)


def _terrain(origin=(1.5, -2.0), resolution=0.025, size=(4.0, 5.0)):
    """Bumps and a step on a non-square map whose resolution is not the patches'."""
    from krocktrav.world.heightmap import Heightmap

    nx, ny = round(size[0] / resolution) + 1, round(size[1] / resolution) + 1
    X, Y = np.meshgrid(np.arange(nx) * resolution, np.arange(ny) * resolution)
    h = 0.08 * np.sin(3.1 * X) * np.cos(2.3 * Y) + 0.15 * (X + 0.5 * Y > 3.0)
    return Heightmap(h.astype(np.float32), resolution, origin)


def test_one_pass_map_equals_cutting_and_classifying_one_by_one(tmp_path):
    """Every known value of the one-pass map is the calibrated probability of cutting that
    pose's patch (exact bilinear oracle, data.patches.cut_loop) and classifying it alone;
    unknown values are exactly the poses whose patch leaves the map."""
    from krocktrav.data.patches import cut_loop
    from krocktrav.learn import predictor
    from krocktrav.use import travmap

    hm = _terrain()
    pred = predictor.load(_model_file(tmp_path / "model.pt", hm=hm))
    geo = travmap.geometry_of(pred)
    tm = travmap.compute(hm, pred, n_headings=8, stride_px=4)
    assert tm.method == "one-pass"
    assert tm.probability.shape == (8, 51, 41)  # every 4th sample of 201 x 161
    compared, spread = 0, []
    for k, yaw in enumerate(tm.headings_rad):
        x, y, _, _ = travmap.lattice_poses(hm, geo, yaw, 4, pred.net.stride)
        # The evaluated pose lies within the grid cell's reach of its grid point.
        gx, gy = travmap.grid_xy(hm, 4)
        gap = np.hypot(x - gx[None, :], y - gy[:, None])
        assert gap.max() <= tm.pose_offset_max_m + 1e-9
        values = tm.probability[k]
        ok = np.isfinite(values)
        patches = cut_loop(hm, x[ok], y[ok], np.full(ok.sum(), yaw), geo)
        assert np.abs(pred.predict(patches) - values[ok]).max() < 1e-4
        # Unknown = the patch has a pixel off the map (cut's own count), nothing else.
        from krocktrav.data.patches import cut

        inside = hm.bounds
        on_map = (x >= inside[0]) & (x <= inside[1]) & (y >= inside[2]) & (y <= inside[3])
        _, outside = cut(hm, x[on_map], y[on_map], np.full(on_map.sum(), yaw), geo)
        assert np.array_equal(ok[on_map], outside == 0)
        assert not ok[~on_map].any()
        compared += int(ok.sum())
        spread.append(values[ok])
    spread = np.concatenate(spread)
    assert compared > 2000 and spread.min() < 0.2 and spread.max() > 0.8  # a real test
    # min / mean over headings: unknown where any heading is.
    assert np.array_equal(np.isnan(tm.minimum), np.isnan(tm.probability).any(axis=0))
    assert np.nanmax(np.abs(tm.minimum - tm.probability.min(axis=0))) == 0


def test_patch_path_classifies_every_grid_pose(tmp_path):
    """Models without one-pass evaluation: the grid poses themselves, cut and classified;
    the one-pass model run this way agrees with its one-pass map where the poses agree
    (heading 0 with a lattice that holds the grid points)."""
    from krocktrav.data.patches import cut
    from krocktrav.learn import predictor
    from krocktrav.use import travmap

    hm = _terrain(origin=(0.0, 0.0), resolution=0.02)
    pred = predictor.load(_model_file(tmp_path / "cnn.pt", name="cnn", hm=hm))
    geo = travmap.geometry_of(pred)
    tm = travmap.compute(hm, pred, n_headings=4, stride_px=6)
    assert tm.method == "patches" and tm.pose_offset_max_m == 0
    gx, gy = travmap.grid_xy(hm, 6)
    X, Y = np.meshgrid(gx, gy)
    for k, yaw in enumerate(tm.headings_rad):
        patches, outside = cut(hm, X.ravel(), Y.ravel(), np.full(X.size, yaw), geo)
        expect = np.where(outside == 0, pred.predict(patches), np.nan).reshape(X.shape)
        got = tm.probability[k]
        assert np.array_equal(np.isnan(got), np.isnan(expect)), (k, np.isnan(got).sum())
        # Float rounding only: the same patches, classified in other batches.
        assert np.nanmax(np.abs(got - expect)) < 1e-4, (k, np.nanmax(np.abs(got - expect)))
    # The one-pass model by both paths: where the lattice holds the grid points (2 cm
    # map, stride 4, pose row and column multiples of 4, headings multiples of 90 deg),
    # the two are the same poses and give the same values.
    geometry = dict(GEOMETRY, pixels=65, pose_row=32, pose_col=20, ahead_m=0.88, behind_m=0.4)
    op = predictor.load(_model_file(tmp_path / "op.pt", geometry=geometry, hm=hm))
    a = travmap.compute(hm, op, 4, 4, method="one-pass")
    b = travmap.compute(hm, op, 4, 4, method="patches")
    assert a.pose_offset_max_m > 0 and b.pose_offset_max_m == 0
    a, b = a.probability, b.probability
    assert np.isfinite(a).sum() > 2000 and np.nanmin(a) < 0.2 and np.nanmax(a) > 0.8
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.nanmax(np.abs(a - b)) < 1e-4


def test_run_writes_the_documented_files(tmp_path):
    """`krocktrav travmap` on a saved heightmap: arrays, sidecar and pictures."""
    import hashlib
    import json
    import subprocess
    import sys

    hm = _terrain()
    hm.save(tmp_path / "terrain" / "bumpy.npy")
    model = _model_file(tmp_path / "model.pt", hm=hm)
    out = tmp_path / "travmap" / "bumpy"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "krocktrav",
            "travmap",
            "--heightmap",
            str(tmp_path / "terrain" / "bumpy.npy"),
            "--model",
            model,
            "--headings",
            "8",
            "--stride-px",
            "5",
            "--threads",
            "1",
            "--out-dir",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    info = json.loads((out / "travmap.json").read_text())
    every = np.load(out / "headings.npy")
    assert every.shape == (8, 41, 33) and every.dtype == np.float32
    assert info["shape"] == [8, 41, 33] and info["stride_px"] == 5
    assert info["resolution_m"] == pytest.approx(5 * 0.025)
    assert info["origin_m"] == [1.5, -2.0]
    assert info["headings_deg"] == [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]
    assert info["method"] == "one-pass" and info["model"]["name"] == "onepass"
    assert info["model"]["temperature"] == pytest.approx(1.7)
    assert info["model"]["sha256"] == hashlib.sha256(open(model, "rb").read()).hexdigest()
    minimum, mean = np.load(out / "min.npy"), np.load(out / "mean.npy")
    assert np.array_equal(minimum, every.min(axis=0), equal_nan=True)
    assert np.allclose(mean, every.mean(axis=0), equal_nan=True)
    assert 0 < info["unknown_fraction"]["min"] < 1
    assert info["unknown_fraction"]["min"] == pytest.approx(np.isnan(minimum).mean())
    for f in info["files"].values():
        assert (out / f).stat().st_size > 0
    import cv2

    picture = cv2.imread(str(out / "min.png"))
    assert picture.shape[0] > 300 and picture.shape[1] > 600


def test_an_ensemble_map_holds_the_spread_of_its_members(tmp_path):
    """With a member (the same network, another seed) the folder gains spread.npy: per
    heading and grid point the standard deviation of the two maps (|p0 - p1| / 2), unknown
    where they are; the probabilities stay the first model's. Another network is refused."""
    from krocktrav.errors import DataError
    from krocktrav.use import oriented_maps, travmap

    hm = _terrain()
    hm.save(tmp_path / "bumpy.npy")
    torch.manual_seed(0)
    first = _model_file(tmp_path / "m0.pt", hm=hm)
    torch.manual_seed(1)
    second = _model_file(tmp_path / "m1.pt", hm=hm)
    npy = str(tmp_path / "bumpy.npy")
    info = travmap.run(npy, first, str(tmp_path / "ens"), 8, 5, member_paths=[second])
    alone = []
    for m, n in ((first, "a"), (second, "b")):
        travmap.run(npy, m, str(tmp_path / n), 8, 5)
        alone.append(np.load(tmp_path / n / "headings.npy"))
    assert oriented_maps.load_dir(tmp_path / "ens").spread is None  # only when asked
    maps = oriented_maps.load_dir(tmp_path / "ens", with_spread=True)
    assert np.array_equal(maps.probs, alone[0], equal_nan=True)
    expected = np.abs(alone[0] - alone[1]) / 2
    assert np.allclose(maps.spread, expected, atol=1e-6, equal_nan=True)
    assert np.array_equal(np.isnan(maps.spread), np.isnan(alone[0]))
    assert np.nanmax(maps.spread) > 0.01  # two seeds disagree somewhere
    assert info["spread"]["members"] == 2 and info["files"]["spread"] == "spread.npy"
    assert maps.info["spread"]["mean"] == pytest.approx(float(np.nanmean(expected)), rel=1e-5)
    assert (tmp_path / "ens" / "spread.png").stat().st_size > 0
    assert oriented_maps.load_dir(tmp_path / "a", with_spread=True).spread is None
    torch.manual_seed(2)
    cnn = _model_file(tmp_path / "cnn.pt", name="cnn")
    with pytest.raises(DataError, match="cnn.pt: ensemble member cnn does not match"):
        travmap.run(npy, first, str(tmp_path / "bad"), 8, 5, member_paths=[cnn])


def test_bad_input_is_named(tmp_path):
    """Missing or unreadable model, a model without or with another patch geometry, a map
    smaller than one patch: each a KrockError naming the file."""
    import json

    from krocktrav.errors import KrockError
    from krocktrav.use import travmap

    hm = _terrain()
    hm.save(tmp_path / "map.npy")
    small = _terrain(size=(1.0, 3.0))
    small.save(tmp_path / "small.npy")
    model = _model_file(tmp_path / "model.pt")
    run = lambda m, h=tmp_path / "map.npy", **kw: travmap.run(  # noqa: E731
        str(h), str(m), str(tmp_path / "out"), 2, 10, threads=1, **kw
    )
    with pytest.raises(KrockError, match="nothere.pt"):
        run(tmp_path / "nothere.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(KrockError, match="junk.pt"):
        run(tmp_path / "junk.pt")
    (tmp_path / "study_geometry.json").write_text(json.dumps(dict(GEOMETRY, pixels=71)))
    with pytest.raises(KrockError, match=r"model.pt.*study_geometry.json.*pixels"):
        run(model, geometry_json=str(tmp_path / "study_geometry.json"))
    with pytest.raises(KrockError, match="small.npy.*smaller than one"):
        run(model, tmp_path / "small.npy")
    bare = torch.load(model, weights_only=True)
    del bare["geometry"]
    bare["sha256"] = predictor.digest(bare)  # a well-formed file that lacks its geometry
    torch.save(bare, tmp_path / "bare.pt")
    with pytest.raises(KrockError, match="bare.pt.*geometry"):
        run(tmp_path / "bare.pt")
    assert not (tmp_path / "out").exists()  # nothing written before the checks pass


# --------------------------------------------------------------------------- workflow

SMALL = "tests/configs/small.yaml"


def _plan(out: str) -> tuple[dict[str, int], list[tuple[str, str]]]:
    """`snakemake -n` output -> jobs by rule, and (rule, wildcards) of every job."""
    table = out.split("Job stats:")[1].split("total")[0]
    counts = {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", table, re.M)}
    jobs, rule = [], None
    for line in out.splitlines():
        if m := re.match(r"^\s*(?:local)?rule (\w+):", line):
            rule = m[1]
        elif m := re.match(r"^\s*wildcards: (.*)$", line):
            jobs.append((rule, m[1]))
    return counts, jobs


def _config(work, **maps) -> str:
    import yaml

    cfg = yaml.safe_load((work / SMALL).read_text())
    for key, value in maps.items():
        section, _, name = key.partition("__")
        cfg.setdefault(section, {})[name] = value
    (work / "changed.yaml").write_text(yaml.safe_dump(cfg))
    return "changed.yaml"


@pytest.fixture
def finished_copy(small_study, tmp_path):
    import shutil

    dest = tmp_path / "copy"
    shutil.copytree(small_study, dest, symlinks=True)
    return dest


def test_adding_a_test_map_and_an_apply_map_plans_only_their_jobs(finished_copy):
    """A model is an input, a map is a target: a new test map plans its own terrain,
    simulation, logs, advancement, patches, test set, evaluation and maps; a new apply map
    its terrain and maps only; nothing upstream of the model, no other map's jobs."""
    from conftest import snakemake

    work = finished_copy
    test = yaml_list(work, "maps", "test") + ["small_rocks"]
    # Planned on as before (plan.maps: a new test map would also get its plan jobs).
    cfg = _config(work, maps__test=test, maps__apply=["small_apply"], plan__maps=["small_test"])
    res = snakemake(work, "-n", "--cores", "2", "--configfile", cfg)
    assert res.returncode == 0, res.stderr[-3000:]
    counts, jobs = _plan(res.stdout + res.stderr)
    seeds = 3  # simulation.test_seeds of the small config
    assert counts == {
        "terrain": 2,
        "simulate": seeds,
        "poses": seeds,
        "advancement": seeds,
        "patches": 1,
        "test_set": 1,
        "evaluate": 1,
        "travmap": 2,
        "oracle": 1,  # its poses re-simulated
        # Leaves that gather every test map (none is upstream of the model).
        "trajectories": 1,  # one job draws every study map
        "contact_sheet": 1,
        "drops_summary": 1,
        "dataset_card": 1,
        "evaluation_summary": 1,
        "oracle_summary": 1,
        "explain": 1,  # Grad-CAM galleries draw from every test map
        "all": 1,
    }, counts
    per_map = [(r, w) for r, w in jobs if w.startswith("map=")]
    assert len(per_map) == sum(counts[r] for r in counts if r not in AGGREGATES)
    assert all(w.split(",")[0] in ("map=small_rocks", "map=small_apply") for _, w in per_map)
    assert {r for r, w in per_map if w.startswith("map=small_apply")} == {"terrain", "travmap"}

    # The apply map's maps really need no simulation: only its two jobs run.
    res = snakemake(
        work, "results/small/travmap/small_apply/min.png", "--cores", "2", "--configfile", cfg
    )
    assert res.returncode == 0, res.stderr[-3000:]
    ran, _ = _plan(res.stdout + res.stderr)
    assert ran == {"terrain": 1, "travmap": 1}, ran
    info = json.loads((work / "results/small/travmap/small_apply/travmap.json").read_text())
    assert info["map"] == "small_apply" and info["model"]["run_id"]

    # A model from elsewhere (here a sweep point's file, as from another study): only the
    # maps rerun, of the test map, the apply map and the tuning map, and the network's
    # tuning and walks on those maps; nothing is retrained.
    cfg = _config(
        work, maps__apply=["small_apply"], travmap__model="results/small/models/p0/model.pt"
    )
    res = snakemake(work, "-n", "--cores", "2", "--configfile", cfg)
    assert res.returncode == 0, res.stderr[-3000:]
    counts, jobs = _plan(res.stdout + res.stderr)
    plans = ("plan_tune_walks", "plan_tune", "plan_gif", "plan_figure", "plan_summary")
    assert counts == {"travmap": 3, "navigate": 2, **dict.fromkeys(plans, 1), "all": 1}, counts
    assert {w for r, w in jobs if r == "travmap"} == {
        "map=small_test",
        "map=small_apply",
        "map=small_bumps",  # plan.tune.maps: the network's threshold is chosen on it
    }


AGGREGATES = (
    "trajectories",
    "contact_sheet",
    "drops_summary",
    "dataset_card",
    "evaluation_summary",
    "oracle_summary",
    "explain",
    "all",
)


def yaml_list(work, section, key):
    import yaml

    return yaml.safe_load((work / SMALL).read_text())[section][key]


def test_bad_map_names_and_models_stop_before_any_job(tmp_path):
    """An apply pattern that matches nothing, a missing or non-model file as travmap.model,
    an unknown map as a target: Snakemake stops at parse or plan time, naming it."""
    from conftest import copy_project, snakemake

    work = copy_project(tmp_path)
    cases = [
        ({"maps__apply": ["small_nosuch*"]}, [], "maps.apply.*small_nosuch"),
        ({"travmap__model": "other/model.pt"}, [], "travmap.model.*other/model.pt"),
        ({"travmap__model": SMALL}, [], "travmap.model.*not a model file"),
        ({"travmap__model": "p9"}, [], "travmap.model.*'p9' is not a sweep point"),
        ({}, ["results/small/travmap/atlantis/min.png"], "map 'atlantis' is not defined"),
    ]
    for change, targets, message in cases:
        cfg = _config(work, **change)
        res = snakemake(work, *targets, "-n", "--cores", "2", "--configfile", cfg)
        assert res.returncode != 0
        assert re.search(message, res.stdout + res.stderr), res.stderr[-2000:]


# --------------------------------------------------------------------------- GeoTIFF

CRS = "EPSG:32632"


def _write_dem(path, hm, pixel_m=None, nodata_box=None, west=500_000.0, north=5_200_000.0):
    """`hm`'s heights as a north-up GeoTIFF in UTM 32N (rasterio), pixel size `pixel_m`
    (default the map's), -9999 as nodata over `nodata_box` (rows, cols of the file)."""
    import rasterio
    from rasterio.transform import Affine

    px = pixel_m or hm.resolution
    z = hm.heights[::-1].astype(np.float32).copy()  # file row 0 is the north edge
    if nodata_box is not None:
        z[nodata_box] = -9999.0
    profile = {
        "driver": "GTiff",
        "width": z.shape[1],
        "height": z.shape[0],
        "count": 1,
        "dtype": "float32",
        "crs": CRS,
        "transform": Affine(px, 0.0, west, 0.0, -px, north),
        "nodata": -9999.0,
    }
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(z, 1)
    return path


def test_geotiff_in_geotiff_out_keeps_crs_transform_and_nodata(tmp_path):
    """`krocktrav travmap dem.tif`: a GeoTIFF in the DEM's CRS, one band per heading then
    min and mean, NaN nodata; each pixel centred on its grid pose (stride 1: the DEM's
    own transform), values those of the map computed on the same heights, and unknown
    wherever a patch touches the DEM's no-data."""
    import subprocess
    import sys

    import rasterio

    from krocktrav.use import travmap
    from krocktrav.world.heightmap import Heightmap

    hm = _terrain(origin=(0.0, 0.0), resolution=0.02, size=(4.0, 3.6))
    box = (slice(20, 40), slice(30, 55))  # near the north-west corner
    dem = _write_dem(tmp_path / "my_dem.tif", hm, nodata_box=box)
    model = _model_file(tmp_path / "model.pt", hm=hm)
    for stride in (1, 5):
        out = tmp_path / f"out{stride}"
        res = subprocess.run(
            [sys.executable, "-m", "krocktrav", "travmap", str(dem), "--model", model]
            + ["--headings", "4", "--stride-px", str(stride), "--threads", "1"]
            + ["--tile-px", "60", "--out-dir", str(out)],
            capture_output=True,
            text=True,
        )
        assert res.returncode == 0, res.stderr[-2000:]
        with rasterio.open(dem) as src, rasterio.open(out / "travmap.tif") as ds:
            assert ds.crs == src.crs and ds.crs.to_epsg() == 32632
            assert ds.count == 4 + 2 and ds.dtypes == ("float32",) * 6
            assert np.isnan(ds.nodata)
            assert ds.descriptions[-2:] == ("minimum over headings", "mean over headings")
            got = ds.read()
            if stride == 1:
                assert ds.transform == src.transform and ds.shape == src.shape
            # Pixel centres sit on the grid poses: grid (gi, gj) is map sample
            # (gi s, gj s), file row (rows - 1 - gi s).
            gy = np.arange(0, src.height, stride)
            for r, c in [(0, 0), (ds.height - 1, ds.width - 1), (3, 7)]:
                gi = len(gy) - 1 - r
                expect = src.xy(src.height - 1 - gi * stride, c * stride)
                assert np.allclose(ds.xy(r, c), expect, atol=1e-6)
        # Values: the map of the same heights and no-data mask, rows north-up.
        mask = np.zeros(hm.shape, bool)
        mask[::-1][box] = True
        same = Heightmap(hm.heights, 0.02, (0.0, 0.0), nodata=mask)
        tm = travmap.compute(same, predictor.load(model), 4, stride)
        want = np.concatenate([tm.probability, tm.minimum[None], tm.mean[None]])[:, ::-1]
        assert np.array_equal(np.isnan(got), np.isnan(want))
        assert np.nanmax(np.abs(got - want)) < 1e-4
        assert np.isfinite(got[-2]).mean() > 0.05
        # Poses on the no-data box are unknown.
        gy, gx = travmap.grid_xy(same, stride)
        on_hole = mask[np.ix_(np.arange(0, hm.shape[0], stride), np.arange(0, hm.shape[1], stride))]
        assert np.isnan(got[-2][::-1][on_hole]).all() and on_hole.any()
        info = json.loads((out / "travmap.json").read_text())
        assert info["geotiff"]["crs"] == CRS and info["files"]["geotiff"] == "travmap.tif"
        assert info["unknown_fraction"]["headings"] == pytest.approx(np.isnan(got[:4]).mean())
        for f in info["files"].values():
            assert (out / f).stat().st_size > 0


def test_geotiff_at_another_resolution_is_resampled_and_a_small_one_refused(tmp_path):
    """A 4 cm DEM is resampled to the model's 2 cm (GDAL's warper): same CRS and extent,
    twice the samples; a DEM smaller than one patch names the size it needs."""
    import rasterio

    from krocktrav.errors import KrockError
    from krocktrav.use import geotiff, travmap

    hm = _terrain(origin=(0.0, 0.0), resolution=0.04, size=(3.2, 2.4))
    dem = _write_dem(tmp_path / "coarse.tif", hm)
    at2, ref = geotiff.read_dem(dem, 0.02)
    assert at2.resolution == 0.02 and at2.shape == (2 * hm.shape[0], 2 * hm.shape[1])
    with rasterio.open(dem) as src:
        assert ref.transform.a == 0.02 and ref.transform.e == -0.02
        assert (ref.transform.c, ref.transform.f) == (src.transform.c, src.transform.f)
    # Bilinear: the resampled surface follows the coarse one (interior, away from edges).
    coarse = hm.heights[2:-2, 2:-2]
    fine = at2.heights[4:-4:2, 4:-4:2]
    n = min(coarse.shape[0], fine.shape[0]), min(coarse.shape[1], fine.shape[1])
    assert np.abs(coarse[: n[0], : n[1]] - fine[: n[0], : n[1]]).max() < 0.1
    model = _model_file(tmp_path / "model.pt", hm=at2)
    info = travmap.run(str(dem), model, str(tmp_path / "out"), 2, 10, threads=1)
    with rasterio.open(tmp_path / "out" / "travmap.tif") as ds:
        assert ds.transform.a == pytest.approx(0.2) and ds.crs.to_epsg() == 32632
        assert ds.shape == tuple(info["shape"][1:])
    small = _terrain(origin=(0.0, 0.0), resolution=0.04, size=(0.8, 0.8))
    tiny = _write_dem(tmp_path / "tiny.tif", small)
    with pytest.raises(KrockError, match=r"tiny.tif.*needs at least 1.24 x 1.24 m \(63 x 63"):
        travmap.run(str(tiny), model, str(tmp_path / "out2"), 2, 10, threads=1)
    # A DEM in degrees is refused, naming its CRS.
    import shutil

    shutil.copy(dem, tmp_path / "degrees.tif")
    with rasterio.open(tmp_path / "degrees.tif", "r+") as ds:
        ds.crs = "EPSG:4326"
    with pytest.raises(KrockError, match="degrees.tif.*EPSG:4326.*not projected"):
        travmap.run(str(tmp_path / "degrees.tif"), model, str(tmp_path / "out3"), 2, 10)


def test_tiled_map_equals_the_whole_map(tmp_path):
    """Tiles much smaller than the map (crops grown by the patch's reach, the lattice
    anchored at the map's origin) give the whole map's values and unknowns."""
    from krocktrav.use import travmap

    hm = _terrain()
    pred = predictor.load(_model_file(tmp_path / "model.pt", hm=hm))
    whole = travmap.compute(hm, pred, 4, 4)
    tiled = travmap.compute_tiled(hm, pred, 4, 4, tile_px=37)
    assert np.array_equal(np.isnan(whole.probability), np.isnan(tiled.probability))
    assert np.nanmax(np.abs(whole.probability - tiled.probability)) < 1e-4
    assert np.isfinite(whole.probability).sum() > 2000


def test_int16_geotiff_with_scale_offset_and_nodata_reads_as_metres(tmp_path):
    """An integer DEM (millimetres, GDAL scale and offset) reads as float metres, its
    nodata value marked, rows flipped to south-up."""
    import rasterio
    from rasterio.transform import Affine

    from krocktrav.use import geotiff

    z = (np.arange(100 * 120).reshape(100, 120) % 300).astype(np.int16)
    z[5:9, 5:9] = -32768
    with rasterio.open(
        tmp_path / "mm.tif",
        "w",
        driver="GTiff",
        width=120,
        height=100,
        count=1,
        dtype="int16",
        crs=CRS,
        transform=Affine(0.02, 0, 5e5, 0, -0.02, 5.2e6),
        nodata=-32768,
    ) as ds:
        ds.write(z, 1)
        ds.scales, ds.offsets = (0.001,), (10.0,)
    hm, ref = geotiff.read_dem(tmp_path / "mm.tif", 0.02)
    assert hm.heights.dtype == np.float32 and ref.flipped
    np.testing.assert_allclose(hm.heights[-1, :3], [10.0, 10.001, 10.002], atol=1e-5)
    assert hm.nodata.sum() == 16 and hm.nodata[::-1][5:9, 5:9].all()
