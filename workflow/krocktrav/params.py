"""The config keys each workflow job reads, and only those: a rule passes them as its
params, so Snakemake reruns a job exactly when a key it reads changes (a changed seed
list adds or drops jobs through the wildcards; it changes no other job)."""

from __future__ import annotations

from krocktrav.sim import second_round

# The seed lists say which jobs exist (the seed is the job's wildcard): no job reads them.
SEED_LISTS = ("seeds", "calibration_seeds", "test_seeds")


def simulate(config: dict, probe_map: bool, uncertain: bool = False) -> dict:
    """A simulation job's keys: the simulation section but its seed lists, the robot, on a
    probe map the probe's episode length and jitter (not its map list or seeds), and in a
    second round drawn where a model is uncertain (`uncertain`) how that draw is made (the
    model is the job's input file)."""
    out = {
        "simulation": {k: v for k, v in config["simulation"].items() if k not in SEED_LISTS},
        "robot": config["robot"],
    }
    if probe_map:
        out["probe"] = {k: v for k, v in config["probe"].items() if k not in ("maps", "seeds")}
    if uncertain:
        out["second_round"] = {k: config["second_round"][k] for k in second_round.DRAW_KEYS}
    return out


def oracle(config: dict) -> dict:
    """An oracle job's keys: the oracle section, what a simulation job reads (its walking
    protocol replays the campaign's job), the label window and threshold."""
    return {
        "oracle": config["oracle"],
        **simulate(config, probe_map=False),
        "advancement": {"window_s": config["advancement"]["window_s"]},
        "patches": {k: config["patches"][k] for k in ("threshold_m", "threshold_fraction")},
    }
