"""Test sets sized to rank (krocktrav.learn.sizing): jobs per test map for a half width."""

from __future__ import annotations

import pandas as pd
import pytest
import yaml

from krocktrav.errors import DataError
from krocktrav.learn import sizing


def _summary(tmp_path, rows):
    path = tmp_path / "summary.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_jobs_scale_with_the_square_of_the_half_width():
    assert sizing.jobs_for(1, 0.06, 0.03) == 4
    assert sizing.jobs_for(2, 0.045, 0.03) == 5  # 2 x 2.25 = 4.5
    assert sizing.jobs_for(2, 0.045, 0.03, margin=1.25) == 6  # 5.6
    # Within the target: its jobs, whatever the margin (a second pass adds none there).
    assert sizing.jobs_for(3, 0.029, 0.03, margin=1.25) == 3
    assert sizing.runs_for(50, 0.06, 0.03) == 200 and sizing.runs_for(50, 0.01, 0.03) == 50


def test_sized_seeds_keep_the_maps_seeds_and_add_unused_ones(tmp_path):
    sim = {"seeds": [0], "test_seeds": {"a": [0, 2], "b": [7]}}
    rows = [
        {"map": "a", "runs": 96, "auc_lo": 0.80, "auc_hi": 0.92, "single_class": False},
        {"map": "b", "runs": 50, "auc_lo": 0.95, "auc_hi": 0.99, "single_class": False},
        {"map": "c", "runs": 45, "auc_lo": None, "auc_hi": None, "single_class": True},
        {"map": "d", "runs": 50, "auc_lo": 0.70, "auc_hi": 0.82, "single_class": False},
    ]
    sized = sizing.sized_seeds(sizing.read_summary(_summary(tmp_path, rows)), sim, 0.03)
    assert sized["a"]["seeds"] == [0, 2, 1, 3, 4, 5, 6, 7]  # 2 jobs x (0.06 / 0.03)^2
    assert sized["b"]["seeds"] == [7]  # +-0.02: within
    assert sized["c"] == {"seeds": [0], "half_width": None}  # one class: no AUC to narrow
    assert sized["d"]["seeds"] == [0, 1, 2, 3]  # not in the mapping: simulation.seeds
    text = sizing.overlay(sized, "summary.csv", 0.03, 1.0, "snakemake ...")
    assert yaml.safe_load(text)["simulation"]["test_seeds"] == {
        m: v["seeds"] for m, v in sized.items()
    }
    assert "#   a: 96 runs, +-0.060 -> 8 jobs" in text and "c: one class" in text


def test_sizing_refuses_what_it_cannot_use(tmp_path):
    bad = _summary(tmp_path, [{"map": "a", "auc": 0.9}])
    with pytest.raises(DataError, match="summary.csv: no columns"):
        sizing.read_summary(bad)
    with pytest.raises(DataError, match="half width 0"):
        sizing.sized_seeds([], {"seeds": [0], "test_seeds": None}, 0.0)
    with pytest.raises(DataError, match="margin 0.5"):
        sizing.sized_seeds([], {"seeds": [0], "test_seeds": None}, 0.03, margin=0.5)
