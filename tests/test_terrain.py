"""The terrain library: the shipped specs, the families' promises, imports, bad specs."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import tifffile
import yaml

from krocktrav.errors import SpecError
from krocktrav.world import families, terrain
from krocktrav.world import spec as kspec
from krocktrav.world.heightmap import Heightmap

ROOT = Path(__file__).resolve().parents[1]
MAPS = ROOT / "maps"


def write_spec(path: Path, **spec) -> Path:
    path.write_text(yaml.safe_dump(spec))
    return path


def spec(tmp_path: Path, name: str = "m.yaml", family: str = "bumps", params=None, **kw) -> Path:
    base = {
        "family": family,
        "seed": 3,
        "size_m": [4.0, 3.0],
        "resolution_m": 0.02,
        "params": params or {},
    }
    base.update(kw)
    return write_spec(tmp_path / name, **base)


# ---------------------------------------------------------------- the shipped library


def test_catalog_has_the_study_maps_and_is_fast():
    t = time.perf_counter()
    cat = kspec.catalog(MAPS)
    assert time.perf_counter() - t < 1.0  # the Snakefile calls it at parse time
    train = [n for n in cat if n.startswith("train_")]
    evals = [n for n in cat if n.startswith("eval_")]
    assert len(train) >= 30 and len(evals) >= 10
    assert "flat" in cat and "real_jacksboro" in cat
    for n, e in cat.items():  # the naming convention the study config relies on
        folder = {"train_": "train", "eval_": "eval", "real_": "real", "probe_": "probe"}.get(
            n[: n.find("_") + 1]
        )
        assert e.spec_path.parent.name == (folder or "maps"), n
    # The slope spec expands to one map per height factor, 1 to 7.
    assert {"train_slope_01_x1", "train_slope_01_x7"} <= set(cat)
    families = {kspec.load_spec(e.spec_path)["family"] for e in cat.values()}
    assert {
        "bumps",
        "holes",
        "steps",
        "rails",
        "bars",
        "slope",
        "ramps",
        "rocks",
        "walls",
        "flat",
        "import",
    } <= families


def test_holes_and_steps_maps_spawn_on_flat_ground_others_take_the_config():
    cat = kspec.catalog(MAPS)
    flat = {n for n in cat if "_holes_" in n or "_steps_" in n}
    assert len(flat) >= 7 and all(cat[n].spawn == "flat" for n in flat)
    assert cat["train_bumps_01"].spawn is None and cat["flat"].spawn is None


def test_eval_maps_use_other_seeds_than_training():
    cat = kspec.catalog(MAPS)
    seeds = {n: kspec.load_spec(e.spec_path)["seed"] for n, e in cat.items()}
    train = {s for n, s in seeds.items() if n.startswith("train_")}
    assert not train & {s for n, s in seeds.items() if n.startswith("eval_")}


def test_every_shipped_map_generates(tmp_path):
    """Each map: float32, finite, the spec's size, not flat unless it is the flat map."""
    cat = kspec.catalog(MAPS)
    for name, e in cat.items():
        if name.startswith("real_"):
            continue  # tested below
        s = kspec.load_spec(e.spec_path)
        hm = terrain.generate(e.spec_path, e.height_scale)
        assert hm.heights.dtype == np.float32 and np.isfinite(hm.heights).all(), name
        assert np.allclose(hm.size_m, s["size_m"]), name
        assert hm.resolution == s["resolution_m"]
        span = float(np.ptp(hm.heights))
        assert (span == 0) == (name == "flat"), name


def test_generation_is_deterministic_per_seed(tmp_path):
    p = MAPS / "train" / "train_rocks_04.yaml"
    a, b = terrain.generate(p), terrain.generate(p)
    assert np.array_equal(a.heights, b.heights)
    other = spec(tmp_path, seed=4)
    same = spec(tmp_path, "n.yaml", seed=3)
    assert not np.array_equal(terrain.generate(other).heights, terrain.generate(same).heights)


def test_real_jacksboro_is_robot_scale():
    hm = terrain.generate(MAPS / "real" / "real_jacksboro.yaml")
    assert hm.resolution == 0.02
    sx, sy = hm.size_m
    # 29.98 x 31.88 km at 1:2000; relief (1076 - 236) m / 2000 = 0.42 m.
    assert 14.5 < sx < 15.5 and 15.5 < sy < 16.5
    assert hm.heights.min() == 0.0 and abs(hm.heights.max() - 0.42) < 0.01
    assert hm.meta["horizontal_scale"] == hm.meta["vertical_scale"] == 0.0005
    # Isotropic scaling keeps the real slopes: some ground steeper than the robot can climb.
    gy, gx = np.gradient(hm.heights, hm.resolution)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    assert 5 < np.median(slope) < 20 and np.percentile(slope, 99) > 25


# ---------------------------------------------------------------- the families' promises


def test_bars_span_2_to_30_cm_wide_and_3_to_30_cm_high(tmp_path):
    p = spec(
        tmp_path,
        family="bars",
        size_m=[10.0, 10.0],
        params={"height_m": [0.03, 0.30], "width_m": [0.02, 0.30], "spacing_m": 1.0},
    )
    h = terrain.generate(p).heights
    # Height ramps along x: the bar tops at the low-x edge are 3 cm, at the high-x edge 30 cm.
    assert abs(h[:, :3].max() - 0.03) < 0.002 and abs(h[:, -3:].max() - 0.30) < 1e-6
    # Width ramps along y: thin bars near y = 0, wide ones near y = ymax. Measure the width
    # as area / (perimeter / 2), which is the width of a long strip, in bands of rows.
    bar = (h > 0).astype(np.uint8)

    def mean_width_px(rows):
        band = bar[rows]
        contours, _ = cv2.findContours(band, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
        return band.sum() / max(sum(cv2.arcLength(c, True) for c in contours) / 2, 1)

    thin, wide = mean_width_px(slice(0, 60)), mean_width_px(slice(440, 501))
    assert thin * 0.02 < 0.06 and 0.2 < wide * 0.02 < 0.4, (thin, wide)


def test_parameters_ramp_along_x_and_y(tmp_path):
    p = spec(
        tmp_path,
        family="holes",
        size_m=[10.0, 10.0],
        params={"depth_m": [0.05, 0.4], "fill": [0.05, 0.4], "period_m": 0.5},
    )
    h = terrain.generate(p).heights
    assert abs(h[:, :5].min() + 0.05) < 0.01 and abs(h[:, -1].min() + 0.4) < 1e-6
    low_y, high_y = (h[:100] < 0).mean(), (h[-100:] < 0).mean()
    assert low_y < 0.15 < 0.25 < high_y, (low_y, high_y)


def test_steps_are_flat_terraces_of_the_step_height(tmp_path):
    p = spec(tmp_path, family="steps", params={"step_m": 0.1, "period_m": 1.0, "levels": 3})
    h = terrain.generate(p).heights
    assert np.allclose(np.unique(h), [0.0, 0.1, 0.2, 0.3], atol=1e-6)


def test_rocks_over_a_base_map(tmp_path):
    base = spec(tmp_path, "base.yaml", family="steps", params={"step_m": 0.1})
    over = spec(
        tmp_path,
        "over.yaml",
        family="rocks",
        seed=9,
        params={"height_m": 0.05, "feature_m": 0.1, "base": "base.yaml"},
    )
    b, o = terrain.generate(base).heights, terrain.generate(over).heights
    d = o - b
    assert d.min() >= 0 and 0.045 < d.max() <= 0.0501
    assert 0.2 < (d > 0).mean() < 0.8


def test_spec_inputs_list_base_specs_and_data_files(tmp_path):
    spec(tmp_path, "base.yaml", family="steps")
    over = spec(tmp_path, "over.yaml", family="rocks", params={"base": "base.yaml"})
    assert kspec.spec_inputs(over) == [str(over), str(tmp_path / "base.yaml")]
    Heightmap(np.zeros((10, 10)), 0.05).save(tmp_path / "hm.npy")
    imp = import_spec(tmp_path, "hm.npy")
    assert kspec.spec_inputs(imp) == [
        str(imp),
        str(tmp_path / "hm.npy"),
        str(tmp_path / "hm.json"),
    ]
    real = kspec.spec_inputs(MAPS / "real" / "real_jacksboro.yaml")
    assert real[1].endswith("jacksboro_fault_dem.npz") and Path(real[1]).is_file()


def test_height_scales_expand_to_maps(tmp_path):
    d = tmp_path / "maps"
    d.mkdir()
    p = spec(d, "hill.yaml", height_scales=[1, 2.5])
    cat = kspec.catalog(d)
    assert set(cat) == {"hill_x1", "hill_x2.5"}
    one = terrain.generate(p, cat["hill_x1"].height_scale).heights
    two = terrain.generate(p, cat["hill_x2.5"].height_scale).heights
    assert np.allclose(two, one * 2.5)


def test_32_m_map_at_2_cm_generates(tmp_path):
    # 1601 x 1601 = 2.56 M samples: fine to generate; heightfield.py tiles it.
    p = spec(tmp_path, size_m=[32.0, 32.0], params={"height_m": 0.2, "period_m": 1.0})
    assert terrain.generate(p).heights.shape == (1601, 1601)


# ---------------------------------------------------------------- imports


def import_spec(tmp_path, file, **params):
    return write_spec(
        tmp_path / "imp.yaml",
        family="import",
        seed=0,
        resolution_m=0.05,
        params={"file": file, **params},
    )


def test_png_8_and_16_bit_with_a_height_scale(tmp_path):
    img8 = np.zeros((20, 30), np.uint8)
    img8[0, :] = 255  # top row of the image = the north (high y) edge
    cv2.imwrite(str(tmp_path / "a.png"), img8)
    hm = terrain.generate(
        import_spec(tmp_path, "a.png", height_scale_m=0.5, file_resolution_m=0.05)
    )
    assert hm.heights.shape == (20, 30)
    assert np.allclose(hm.heights[-1], 0.5) and np.allclose(hm.heights[:-1], 0.0)

    img16 = np.arange(600, dtype=np.uint16).reshape(20, 30) * 100
    cv2.imwrite(str(tmp_path / "b.png"), img16)
    hm = terrain.generate(
        import_spec(tmp_path, "b.png", height_scale_m=2.0, file_resolution_m=0.05)
    )
    assert np.allclose(hm.heights, img16[::-1] / 65535 * 2.0, atol=1e-6)


def test_npy_with_and_without_sidecar_and_resampling(tmp_path):
    h = np.random.default_rng(0).uniform(0, 0.2, (21, 41)).astype(np.float32)
    np.save(tmp_path / "raw.npy", h)
    hm = terrain.generate(import_spec(tmp_path, "raw.npy", file_resolution_m=0.05, offset_m=1.0))
    assert np.allclose(hm.heights, h + 1.0)  # .npy rows run south to north, like Heightmap
    # A saved Heightmap states its resolution; 0.1 m/px resampled to 0.05 m/px keeps the nodes.
    Heightmap(h, 0.1).save(tmp_path / "hm.npy")
    hm = terrain.generate(import_spec(tmp_path, "hm.npy"))
    assert hm.heights.shape == (41, 81) and np.allclose(hm.size_m, (4.0, 2.0))
    assert np.allclose(hm.heights[::2, ::2], h, atol=1e-6)


def test_geotiff_reads_its_pixel_scale(tmp_path):
    h = np.random.default_rng(1).uniform(100, 101, (12, 16)).astype(np.float32)
    geo = [
        (33550, "d", 3, (0.05, 0.05, 0.0), False),  # ModelPixelScale
        (34735, "H", 8, (1, 1, 0, 1, 1024, 0, 1, 1), False),
    ]  # projected model
    tifffile.imwrite(tmp_path / "dem.tif", h, extratags=geo)
    hm = terrain.generate(import_spec(tmp_path, "dem.tif", subtract_min=True))
    assert np.allclose(hm.heights, h[::-1] - h.min(), atol=1e-5)
    with pytest.raises(SpecError, match=r"imp\.yaml.*params\.file_resolution_m"):
        terrain.generate(import_spec(tmp_path, "dem.tif", file_resolution_m=0.02))


# ---------------------------------------------------------------- bad specs


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"family": "moon"}, "family"),
        ({"size_m": [-1.0, 3.0]}, "size_m"),
        ({"size_m": [4.0]}, "size_m"),
        ({"resolution_m": 0}, "resolution_m"),
        ({"resolution_m": 0.03}, "resolution_m"),  # 4 m is not a whole number of 3 cm pixels
        ({"seed": -1}, "seed"),
        ({"seed": None}, "seed"),
        ({"colour": "red"}, "colour"),
        ({"params": {"height_m": float("nan")}}, "params.height_m"),
        ({"params": {"height_m": [0.1, 0.2, 0.3]}}, "params.height_m"),
        ({"params": {"octaves": 0}}, "params.octaves"),
        ({"params": {"heigth_m": 0.1}}, "params.heigth_m"),
        ({"height_scales": [1, -2]}, "height_scales"),
        ({"spawn": "anywhere"}, "spawn"),
    ],
)
def test_bad_specs_name_file_and_field(tmp_path, change, field):
    p = spec(tmp_path, "bad_spec.yaml", **change)
    with pytest.raises(SpecError) as e:
        kspec.load_spec(p)
    assert "bad_spec.yaml" in str(e.value) and f"'{field}'" in str(e.value), str(e.value)


def test_bad_imports_name_file_and_field(tmp_path):
    def fails(field, **params):
        p = import_spec(tmp_path, **params)
        with pytest.raises(SpecError) as e:
            terrain.generate(p)
        assert "imp.yaml" in str(e.value) and f"'{field}'" in str(e.value), str(e.value)

    fails("params.file", file="missing.npy", file_resolution_m=0.05)
    fails("params.file", file="dem.xyz", file_resolution_m=0.05)
    inf = np.zeros((10, 10), np.float32)
    inf[3, 4] = np.inf  # NaN is no-data (test_nodata.py); infinite is corrupt
    np.save(tmp_path / "inf.npy", inf)
    fails("params.file", file="inf.npy", file_resolution_m=0.05)
    np.save(tmp_path / "ok.npy", np.zeros((10, 10), np.float32))
    fails("params.file_resolution_m", file="ok.npy")  # a bare .npy states no resolution
    Heightmap(np.zeros((10, 10)), 0.1).save(tmp_path / "hm.npy")
    fails("params.file_resolution_m", file="hm.npy", file_resolution_m=0.05)  # file says 0.1
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((10, 10), np.uint8))
    fails("params.height_scale_m", file="a.png", file_resolution_m=0.05)
    # A size that does not match the file at the stated resolution.
    p = write_spec(
        tmp_path / "imp.yaml",
        family="import",
        seed=0,
        resolution_m=0.05,
        size_m=[1.0, 1.0],
        params={"file": "ok.npy", "file_resolution_m": 0.05},
    )
    with pytest.raises(SpecError, match=r"imp\.yaml.*'size_m'.*does not match the file"):
        terrain.generate(p)


def test_missing_spec_and_missing_base_are_named(tmp_path):
    with pytest.raises(SpecError, match="nowhere.yaml"):
        kspec.load_spec(tmp_path / "nowhere.yaml")
    p = spec(tmp_path, "r.yaml", family="rocks", params={"base": "gone.yaml"})
    with pytest.raises(SpecError, match=r"r\.yaml.*'params\.base'.*gone\.yaml"):
        kspec.load_spec(p)
    p = spec(tmp_path, "loop.yaml", family="rocks", params={"base": "loop.yaml"})
    with pytest.raises(SpecError, match=r"loop\.yaml.*'params\.base'.*itself"):
        kspec.load_spec(p)


# ---------------------------------------------------------------- outputs


def test_cli_build_and_contact_sheet(tmp_path):
    exe = [sys.executable, "-m", "krocktrav"]
    outs = []
    for name, scale in [("train_bars_03", 1.0), ("train_slope_01", 7.0)]:
        out = tmp_path / f"{name}.npy"
        subprocess.run(
            exe
            + [
                "terrain",
                "--spec",
                str(MAPS / "train" / f"{name}.yaml"),
                "--height-scale",
                str(scale),
                "--out",
                str(out),
                "--preview",
                str(tmp_path / f"{name}.png"),
            ],
            check=True,
        )
        outs.append(str(out))
    hm = Heightmap.load(outs[0])
    assert hm.heights.shape == (401, 601)
    info = json.loads((tmp_path / "train_bars_03.json").read_text())
    assert info["meta"]["family"] == "bars" and info["meta"]["seed"] == 143
    prev = cv2.imread(str(tmp_path / "train_bars_03.png"))
    assert prev.shape == (401, 601, 3)  # one pixel per sample, north up
    subprocess.run(
        exe + ["contact-sheet", "--inputs", *outs, "--out", str(tmp_path / "sheet.png")], check=True
    )
    sheet = cv2.imread(str(tmp_path / "sheet.png"))
    assert sheet is not None and sheet.shape[1] > 2 * 220
    assert not list(tmp_path.glob("*.part")) and not list(tmp_path.glob(".*"))


def test_cli_bad_spec_is_one_clear_line(tmp_path):
    p = spec(tmp_path, "bad.yaml", family="moon")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "krocktrav",
            "terrain",
            "--spec",
            str(p),
            "--out",
            str(tmp_path / "x.npy"),
            "--preview",
            str(tmp_path / "x.png"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "bad.yaml" in r.stderr and "'family'" in r.stderr
    assert "Traceback" not in r.stderr


def test_readme_documents_every_family_and_parameter():
    text = (MAPS / "README.md").read_text()
    for name, fam in families.FAMILIES.items():
        assert f"### `{name}`" in text, name
        for param in fam.params:
            assert f"| `{param}` |" in text, (name, param)
