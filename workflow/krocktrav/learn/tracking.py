"""MLflow: where runs go, configured in one place.

With `mlflow.tracking_uri` unset the store is SQLite at <results>/mlflow.db: nothing
for the user to set. The store, the experiment and the study's parent run are created
once, upstream of every training job (parallel first use of one SQLite store races).
"""

from __future__ import annotations

import os
from pathlib import Path

from krocktrav.io import read_json, write_json

# No network here and no reason to phone home.
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")


def tracking_uri(cfg: dict) -> str:
    uri = cfg["mlflow"]["tracking_uri"]
    if uri:
        return uri
    return f"sqlite:///{(Path(cfg['results']) / 'mlflow.db').resolve()}"


def init_study(cfg: dict, train_maps: list[str], out_json: str) -> dict:
    import mlflow

    uri = tracking_uri(cfg)
    mlflow.set_tracking_uri(uri)
    name = cfg["mlflow"]["experiment"]
    exp = mlflow.get_experiment_by_name(name)
    exp_id = exp.experiment_id if exp else mlflow.create_experiment(name)
    with mlflow.start_run(experiment_id=exp_id, run_name="study") as run:
        mlflow.set_tag("krocktrav.role", "study")
        # The study run does not depend on the test maps: adding one adds its own runs.
        mlflow.log_param("maps.train", ",".join(train_maps))
    study = {"tracking_uri": uri, "experiment_id": exp_id, "study_run_id": run.info.run_id}
    write_json(out_json, study)
    return study


def open_study(study_json: str) -> dict:
    import mlflow

    study = read_json(study_json)
    mlflow.set_tracking_uri(study["tracking_uri"])
    return study
