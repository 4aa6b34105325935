"""MLflow records of the sample tables a run reads (train, validation, a test map's).

A dataset is logged by its rows' digest, once per experiment; runs link to it."""

from __future__ import annotations

import logging

log = logging.getLogger(__name__)


def dataset(samples, name: str, source: str | None = None):
    """A split table as an MLflow dataset (digest of its rows; no patches are copied)."""
    import warnings

    import mlflow

    cols = [c for c in ("map", "seed", "episode", "t", "index", "label") if c in samples]
    with warnings.catch_warnings():  # "integer columns cannot hold NaN": ours never do
        warnings.simplefilter("ignore", UserWarning)
        return mlflow.data.from_pandas(samples[cols], source=source, name=name, targets="label")


def log_input(data, context: str, tries: int = 5) -> None:
    """mlflow.log_input, safe against a sibling job: two training jobs that log the same
    dataset at once both find it missing and both insert it, and the second insert fails
    on the store's unique (experiment, name, digest). Tried again, the dataset is found
    and only linked to this run."""
    import time

    import mlflow
    from mlflow.exceptions import MlflowException

    for attempt in range(tries):
        try:
            mlflow.log_input(data, context=context)
            return
        except MlflowException as e:
            if "UNIQUE constraint failed" not in str(e) or attempt == tries - 1:
                raise
            log.warning("dataset %s logged by another job at once; linking it", data.name)
            time.sleep(0.2 * (attempt + 1))
