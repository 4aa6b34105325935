"""MLflow: where runs go and what they hold, configured in one place.

With `mlflow.tracking_uri` unset the store is SQLite at <results>/mlflow.db and artifacts
go to <results>/mlartifacts: nothing for the user to set, nothing outside the results
folder. `mlflow/study.json` holds no absolute path: the store is found from the study
file's own folder, so a copied results folder writes into its own copy of the store (the
artifact paths the store keeps are moved along the first time, `_relocate`).

Runs: one parent run per study (`mlflow-init`, found again rather than duplicated when
the job reruns); under it one child run per sweep point and per learning-curve model
(params, per-epoch metrics, the model in MLflow's pytorch or sklearn flavour with a
signature and input example, the datasets as inputs), one per test map's evaluation and
one per evaluated set of maps (summary). A finished run is never written into again,
but for the study run, which takes the selected model's headline metrics from the
summary (learn.summary.log_headline).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import sqlite3
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

from krocktrav.errors import KrockError
from krocktrav.files import read_json, write_json
from krocktrav.learn.datasets import dataset, log_input

log = logging.getLogger(__name__)

# No network here and no reason to phone home; an unreachable server fails at once
# instead of retrying for minutes (MLflow's defaults: 7 retries, 120 s per request).
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "10")

# The tag that makes the MLflow UI open the experiment in its model-training view.
EXPERIMENT_TAGS = {"mlflow.experimentKind": "custom_model_development"}
STORE, ARTIFACTS = "mlflow.db", "mlartifacts"
# Tag of a training run: what identifies its job (replace_earlier_runs).
JOB_KEY = "krocktrav.job_key"


class TrackingError(KrockError):
    """The tracking store cannot be reached or used."""


def results_dir(study_json: str | Path) -> Path:
    """The study's results folder: study.json lives in <results>/mlflow/."""
    return Path(study_json).resolve().parent.parent


def _local_uri(results: Path) -> str:
    return f"sqlite:///{results / STORE}"


def check_server(uri: str, timeout_s: float) -> None:
    """Stop with one line naming `uri` when no tracking server answers in `timeout_s`."""
    if not uri.startswith(("http://", "https://")):
        return
    try:
        with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=timeout_s) as r:
            r.read(64)
    except (urllib.error.URLError, OSError, ValueError) as e:
        reason = getattr(e, "reason", e)
        raise TrackingError(
            f"mlflow.tracking_uri '{uri}': no MLflow tracking server answered within "
            f"{timeout_s:g} s ({reason}); start it (scripts/mlflow_server.sh start) or fix "
            "the URI. Nothing was written."
        ) from e


def connect(study: dict, results: Path) -> str:
    """Point MLflow at the study's store; the URI."""
    import mlflow

    os.environ["MLFLOW_HTTP_REQUEST_TIMEOUT"] = str(int(np.ceil(study.get("timeout_s", 10))))
    uri = study.get("tracking_uri") or _local_uri(results)
    check_server(uri, study.get("timeout_s", 10))
    mlflow.set_tracking_uri(uri)
    return uri


def _relocate(results: Path, experiment_id: str) -> None:
    """When the results folder was copied or moved, make the store's artifact paths (kept
    absolute by MLflow) point into this folder, so that nothing is written into the old."""
    import mlflow

    exp = mlflow.get_experiment(experiment_id)
    new = (results / ARTIFACTS).as_uri()
    old = exp.artifact_location
    if old == new or not old.startswith("file://"):
        return
    log.warning("results folder moved or copied: artifact paths %s -> %s", old, new)
    with sqlite3.connect(results / STORE, timeout=30) as db:
        for table, col in (
            ("experiments", "artifact_location"),
            ("runs", "artifact_uri"),
            ("logged_models", "artifact_location"),
            ("model_versions", "source"),
            ("model_versions", "storage_location"),
        ):
            with contextlib.suppress(sqlite3.OperationalError):  # table of another version
                db.execute(
                    f"UPDATE {table} SET {col} = ? || substr({col}, ?) WHERE {col} LIKE ?",
                    (new, len(old) + 1, old.replace("%", r"\%") + "%"),
                )


def _store_ready(db: Path) -> bool:
    """Whether `db` is a complete MLflow store: its schema migrations recorded as done."""
    try:
        with contextlib.closing(sqlite3.connect(f"file:{db}?mode=ro", uri=True)) as con:
            tables = {r[0] for r in con.execute("select name from sqlite_master")}
            return {"alembic_version", "experiments", "runs"} <= tables and bool(
                con.execute("select version_num from alembic_version").fetchall()
            )
    except sqlite3.DatabaseError:
        return False


def create_store(results: Path) -> None:
    """The SQLite store, created atomically: migrated under a temporary name beside it and
    renamed when complete, so a kill during creation never leaves a half-migrated store.
    An existing store that is not complete stops with the exact recovery."""
    import mlflow

    db = results / STORE
    if db.exists():
        if not _store_ready(db):
            raise TrackingError(
                f"{db}: not a complete MLflow store (creation was interrupted before this "
                "version made stores atomically, or the file is damaged). If it holds no "
                f"runs you need, delete it and rerun the same command: rm {db}"
            )
        return
    from krocktrav.files import atomic_path

    with atomic_path(db) as tmp:
        tmp.unlink()  # SQLite creates the file itself
        mlflow.set_tracking_uri(f"sqlite:///{tmp}")
        mlflow.MlflowClient().search_experiments()  # runs every schema migration
        mlflow.set_tracking_uri(None)


def replace_earlier_runs(
    experiment_id: str, parent_run_id: str, run_name: str, job_key: str | None = None
) -> None:
    """Before a job's run starts: earlier runs of this name under this parent that the new
    one replaces. A run left RUNNING by a killed job ends KILLED (kept, as the record of the
    kill). A FINISHED run of the same job is deleted (MLflow's soft delete): its job was
    killed after the run ended but before Snakemake recorded the outputs, and the rerun
    logs the same run again. The same job is the same `job_key` (training: name,
    hyperparameters, data and code); runs given no key (selection, evaluation, summaries:
    views of the current models) replace every finished run of their name. Training runs
    of other keys stay: they are the history of earlier configurations."""
    import mlflow

    client = mlflow.MlflowClient()
    earlier = client.search_runs(
        [experiment_id],
        filter_string=(
            f"tags.`mlflow.parentRunId` = '{parent_run_id}' and attributes.run_name = '{run_name}'"
        ),
    )
    for run in earlier:
        if run.info.status == "RUNNING":
            log.warning(
                "run %s (%s) was left RUNNING by a killed job: KILLED", run.info.run_id, run_name
            )
            client.set_terminated(run.info.run_id, status="KILLED")
        elif run.info.status == "FINISHED" and job_key in (None, run.data.tags.get(JOB_KEY)):
            log.warning("run %s (%s) is replaced by this job's rerun", run.info.run_id, run_name)
            client.delete_run(run.info.run_id)


def job_key(**parts) -> str:
    """What makes two runs the same job (sorted keys: reordering a config changes nothing)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def study_key(train_maps: list[str]) -> str:
    return hashlib.sha256(",".join(sorted(train_maps)).encode()).hexdigest()[:16]


def init_study(cfg: dict, train_maps: list[str], out_json: str) -> dict:
    """The store, the experiment (tagged for the training view, artifacts in the results
    folder) and the study's parent run, found again if a run of the same study exists."""
    import mlflow

    results = results_dir(out_json)
    m = cfg["mlflow"]
    study = {
        # null: the SQLite store beside this file's folder (<results>/mlflow.db).
        "tracking_uri": m["tracking_uri"],
        "experiment": m["experiment"],
        "registered_model": m["registered_model"],
        "timeout_s": m["timeout_s"],
    }
    if not m["tracking_uri"]:
        create_store(results)
    connect(study, results)
    exp = mlflow.get_experiment_by_name(m["experiment"])
    if exp is None:
        location = None if m["tracking_uri"] else (results / ARTIFACTS).as_uri()
        exp_id = mlflow.create_experiment(
            m["experiment"], artifact_location=location, tags=EXPERIMENT_TAGS
        )
    else:
        exp_id = exp.experiment_id
        for k, v in EXPERIMENT_TAGS.items():
            mlflow.MlflowClient().set_experiment_tag(exp_id, k, v)
    if not m["tracking_uri"]:
        _relocate(results, exp_id)
    key = study_key(train_maps)
    found = mlflow.search_runs(
        [exp_id],
        filter_string=f"tags.`krocktrav.role` = 'study' and tags.`krocktrav.study` = '{key}'",
        order_by=["attributes.start_time ASC"],
        output_format="list",
        max_results=1,
    )
    if found:
        run_id = found[0].info.run_id
        log.info("study run %s found again", run_id)
        if found[0].info.status == "RUNNING":  # a kill right after it was created
            mlflow.MlflowClient().set_terminated(run_id, status="FINISHED")
    else:
        with mlflow.start_run(
            experiment_id=exp_id,
            run_name="study",
            tags={"krocktrav.role": "study", "krocktrav.study": key, **code_tags()},
        ) as run:
            # The study run does not depend on the test maps: adding one adds its own runs.
            mlflow.log_param("maps.train", ",".join(train_maps))
        run_id = run.info.run_id
    study |= {"experiment_id": exp_id, "study_run_id": run_id}
    write_json(out_json, study)
    return study


def open_study(study_json: str) -> dict:
    """study.json, with MLflow pointed at its store."""
    study = read_json(study_json)
    results = results_dir(study_json)
    study["uri"] = connect(study, results)
    if not study.get("tracking_uri"):
        _relocate(results, study["experiment_id"])
    return study


def code_tags() -> dict[str, str]:
    """The code version: the package version and a hash of its source files."""
    from krocktrav import __version__, deps

    h = hashlib.sha256()
    for f in sorted(deps.ROOT.rglob("*.py")):
        h.update(f.read_bytes())
    return {"krocktrav.version": __version__, "krocktrav.code_sha256": h.hexdigest()[:16]}


def flat(d: dict, prefix: str = "") -> dict:
    """Nested hyperparameters as MLflow params: {"augment": {"mirror": 1}} -> augment.mirror."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out |= flat(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def finite(m: dict) -> dict[str, float]:
    return {
        k: float(v)
        for k, v in m.items()
        if isinstance(v, int | float | np.floating | np.integer) and np.isfinite(v)
    }


class TrainingRun:
    def __init__(self, run_id: str, name: str = "model"):
        self.run_id, self.name = run_id, name
        self.history: list[dict] = []  # per-epoch metrics, for the curves figure

    def log_epoch(self, m: dict, step: int) -> None:
        import mlflow

        self.history.append({"epoch": step, **m})
        mlflow.log_metrics(finite(m), step=step)

    def finish(self, result: dict, model, val_set) -> None:
        """Kept-epoch metrics, calibration, the figures and the model (MLflow flavour +
        our file). Everything is logged at the kept epoch's step: MLflow links a logged
        model to its run's metrics at the model's step, so the model page shows the
        kept epoch's validation scores (at step 0 it showed the first epoch's)."""
        import mlflow

        from krocktrav.learn import figures

        step = int(result["epoch"])
        keys = ("val_auc", "val_accuracy", "val_precision", "val_recall", "val_f1")
        best = {f"best_{k}": result[k] for k in keys if k in result}
        cal = {k: result[k] for k in ("temperature", "bias", "val_ece_before", "val_ece_after")}
        runs = {"best_epoch": result["epoch"], "epochs_run": result["epochs_run"]}
        mlflow.log_metrics(finite(best | cal | runs), step=step)
        logits = model.logits(val_set.patches())
        for name, fig in figures.training_figures(
            self.history, val_set.labels, logits, model.calibrated(logits), step
        ).items():
            mlflow.log_figure(fig, f"figures/{name}.png")
            figures.close(fig)
        example = val_set.patches(np.arange(min(4, len(val_set))))
        result["model_id"] = log_model(model, example, f"{self.name}-{model.name}", step)


def log_model(model, example: np.ndarray, name: str = "model", step: int = 0) -> str:
    """The model in MLflow's own flavour (pytorch, or sklearn for the baseline), with a
    signature and input example, named `name` (e.g. p8-onepass) and linked to its run's
    metrics at `step`; returns its logged-model id."""
    import mlflow
    from mlflow.models import infer_signature

    params = {"temperature": model.temperature, "bias": model.bias, "model": model.name}
    if model.forest is not None:
        from krocktrav.learn import baseline

        b = model.hyperparameters["baseline"]
        feats = baseline.hog_features(example, b["cell_px"], b["orientations"])
        info = mlflow.sklearn.log_model(
            model.forest,
            name=name,
            signature=infer_signature(feats, model.forest.predict_proba(feats)),
            input_example=feats,
            serialization_format="skops",
            skops_trusted_types=baseline.TRUSTED,
            pip_requirements=_pins("scikit-learn", "skops", "numpy"),
            params=params,
            step=step,
            tags={"krocktrav.input": "HOG features: krocktrav.learn.baseline.hog_features"},
        )
    else:
        import torch

        net = model.net.cpu().eval()
        x = torch.as_tensor(example[:, None]).contiguous()
        with torch.no_grad():
            out = net(x).numpy()
        info = mlflow.pytorch.log_model(
            net,
            name=name,
            signature=infer_signature(x.numpy(), out),
            input_example=x.numpy(),
            serialization_format="pt2",
            pip_requirements=_pins("torch", "numpy"),
            params=params,
            step=step,
            tags={
                "krocktrav.input": "(n, 1, p, p) heights relative to the pose; logits out: "
                "P(traversable) = sigmoid(logit / temperature + bias)"
            },
        )
    return info.model_id


def _pins(*names: str) -> list[str]:
    from importlib.metadata import version

    return [f"{n}=={version(n)}" for n in names]


@contextlib.contextmanager
def training_run(
    study_json: str, name: str, role: str, hp: dict, train_set, val_set, fraction, excluded=()
):
    """A child run of the study for one model being trained (ends FAILED on an error);
    `excluded`: the maps left out of its training (a held-out model)."""
    import mlflow

    study = open_study(study_json)
    run_name = f"{name} {hp['model']}"
    train_data = dataset(train_set.samples, "train")
    val_data = dataset(val_set.samples, "validation")
    code = code_tags()
    key = job_key(
        name=name,
        hp=hp,
        fraction=fraction,
        train=train_data.digest,
        validation=val_data.digest,
        code=code["krocktrav.code_sha256"],
    )
    tags = {
        "krocktrav.role": role,
        "krocktrav.name": name,
        "krocktrav.model": hp["model"],
        JOB_KEY: key,
    }
    replace_earlier_runs(study["experiment_id"], study["study_run_id"], run_name, key)
    with mlflow.start_run(
        experiment_id=study["experiment_id"],
        run_name=run_name,
        parent_run_id=study["study_run_id"],
        tags=tags | code,
    ) as run:
        mlflow.log_params(
            flat(hp)
            | {
                "name": name,
                "train_fraction": fraction,
                "train_samples": len(train_set),
                "val_samples": len(val_set),
                "patch_pixels": train_set.shape[-1],
            }
            | ({"excluded_maps": ",".join(excluded)} if excluded else {})
        )
        log_input(train_data, "training")
        log_input(val_data, "validation")
        yield TrainingRun(run.info.run_id, name)


@contextlib.contextmanager
def child_run(study: dict, run_name: str, tags: dict):
    """A new child run of the study (evaluation, summary); ends FAILED on an error."""
    import mlflow

    replace_earlier_runs(study["experiment_id"], study["study_run_id"], run_name)
    with mlflow.start_run(
        experiment_id=study["experiment_id"],
        run_name=run_name,
        parent_run_id=study["study_run_id"],
        tags=tags | code_tags(),
    ) as run:
        yield run
