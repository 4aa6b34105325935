"""The MLflow UI as a user opens it: headless Chromium on the small study's store.

`mlflow ui` on 127.0.0.1 with light settings (one worker, no job runner), Debian's
Chromium driven by Playwright (its own browser download is unreachable here; .ci/run
installs `chromium` with apt-get). Skips, saying why, where no browser is installed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from conftest import ROOT

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SCREENSHOT = ROOT / "docs/img/mlflow_runs.png"


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _browser():
    """Debian's Chromium and Playwright's sync API; the test skips, saying why, without."""
    chromium = _chromium()
    if chromium is None:
        pytest.skip("no Chromium on this machine (Debian: apt-get install chromium; .ci/run does)")
    return chromium, pytest.importorskip("playwright.sync_api").sync_playwright


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ui(small_study, tmp_path):
    """`mlflow ui` on the small study's store; stopped by PID after the test."""
    port = _free_port()
    db = small_study / "results/small/mlflow.db"
    env = {
        **os.environ,
        "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false",
        "MLFLOW_DISABLE_TELEMETRY": "true",
    }
    log = open(tmp_path / "ui.log", "w")  # noqa: SIM115 (closed below)
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "mlflow"), "ui", "--backend-store-uri"]
        + [f"sqlite:///{db}", "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                urllib.request.urlopen(f"{url}/health", timeout=2).read()
                break
            except OSError:
                assert proc.poll() is None, (tmp_path / "ui.log").read_text()[-2000:]
                assert time.monotonic() < deadline, "mlflow ui did not answer in 120 s"
                time.sleep(0.5)
        yield url
    finally:
        os.killpg(proc.pid, signal.SIGTERM)  # the server and its worker, by process group
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()


def test_mlflow_ui_shows_study_sweep_and_test_metrics(small_study, ui, tmp_path):
    chromium, sync_playwright = _browser()
    import mlflow

    res = small_study / "results/small"
    study = json.loads((res / "mlflow/study.json").read_text())
    mlflow.set_tracking_uri(f"sqlite:///{res / 'mlflow.db'}")
    (ev,) = mlflow.search_runs(
        [study["experiment_id"]],
        filter_string="tags.`krocktrav.role` = 'evaluation'",
        output_format="list",
    )
    test_auc = ev.data.metrics["test_auc"]
    exp = f"{ui}/#/experiments/{study['experiment_id']}"
    # The UI's own switch to its model-training view (the experiment is tagged for it too).
    view = "?workflowType=machine_learning"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        page = browser.new_page(viewport={"width": 1500, "height": 900})
        page.goto(f"{exp}/runs{view}")
        page.get_by_text("study", exact=True).first.wait_for(timeout=60000)
        assert page.get_by_text("Model training").first.is_visible()
        assistant = page.locator("[data-component-id='mlflow.assistant.chat_panel.close']")
        if assistant.count():
            assistant.first.click()
        # Unfold the study run: its children are the sweep points and the evaluations.
        row = page.locator("[role=row]", has_text="study").first
        row.locator("button[data-component-id*='runnamecellrenderer']").first.click()
        for name in ("p0 cnn", "p1 cnn", "p2 hog_rf", "lc30 ", "selection", "evaluate small_test"):
            page.get_by_text(name).first.wait_for(timeout=30000)
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=tmp_path / "runs.png")
        # The selected model's test metrics, in the evaluation run's own page.
        page.goto(f"{exp}/runs/{ev.info.run_id}{view}")
        page.get_by_text("test_auc", exact=True).first.wait_for(timeout=60000)
        body = page.inner_text("body")
        assert f"test_auc\n{test_auc!r}"[:15] in body, body[:3000]  # shown in full
        assert "test_average_precision" in body and "test_ece" in body
        page.screenshot(path=tmp_path / "evaluation.png")
        browser.close()
    assert (tmp_path / "runs.png").stat().st_size > 10_000
    if os.environ.get("KROCK_UPDATE_SCREENSHOTS"):
        shutil.copy(tmp_path / "runs.png", SCREENSHOT)
        shutil.copy(tmp_path / "evaluation.png", SCREENSHOT.with_name("mlflow_evaluation.png"))


def _sidebar_is_genai(page) -> bool:
    """MLflow's GenAI sidebar lists Judges and Sessions; its model-training one does not."""
    body = page.inner_text("body")
    return "Judges" in body and "Sessions" in body


def test_mlflow_ui_model_page_and_model_training_view(small_study, ui):
    """A network's model page (the best network point: the selected model may be the
    forest, which has no epochs): named after its point, the kept epoch's scores, in the
    model-training view; and the view as README.md describes it (MLflow 3.18's own
    behaviour, mlflow/mlflow#24498): a link's `workflowType` holds for that page only,
    the sidebar's "Model training" switch holds while one browses."""
    chromium, sync_playwright = _browser()
    import mlflow

    res = small_study / "results/small"
    study = json.loads((res / "mlflow/study.json").read_text())
    val = json.loads((res / "models/selected.json").read_text())["candidates"]
    mlflow.set_tracking_uri(f"sqlite:///{res / 'mlflow.db'}")
    metrics = {p: json.loads((res / f"models/{p}/metrics.json").read_text()) for p in val}
    point = max((p for p in val if metrics[p]["hyperparameters"]["model"] != "hog_rf"), key=val.get)
    model = mlflow.get_logged_model(metrics[point]["model_id"])
    assert model.name == f"{point}-{metrics[point]['hyperparameters']['model']}"
    kept = mlflow.get_run(model.source_run_id).data.metrics
    # The first epoch's score, which the page must not show where it differs from the kept.
    first = mlflow.MlflowClient().get_metric_history(model.source_run_id, "val_auc")[0].value
    exp = f"{ui}/#/experiments/{study['experiment_id']}"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        page = browser.new_page(viewport={"width": 1500, "height": 900})
        page.goto(f"{exp}/models/{model.model_id}?workflowType=machine_learning")
        page.get_by_text(model.name, exact=True).first.wait_for(timeout=60000)
        page.get_by_text("best_val_auc", exact=True).first.wait_for(timeout=30000)
        body = page.inner_text("body")
        assert not _sidebar_is_genai(page), body[:2000]
        assert f"val_auc\n-\n{point} " in body, body[:3000]  # the model's own run
        shown = body.split("\nval_auc\n", 1)[1].split("\n")[2]
        assert float(shown) == pytest.approx(kept["best_val_auc"], abs=1e-12), (shown, kept)
        if first != kept["best_val_auc"]:
            assert float(shown) != pytest.approx(first, abs=1e-12)
        browser.close()

        # A link's workflowType: the runs table opens in the model-training view, but a
        # click on a run drops the parameter and the sidebar is GenAI's again.
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        page = browser.new_page(viewport={"width": 1500, "height": 900})
        page.goto(f"{exp}/runs?workflowType=machine_learning")
        page.get_by_text("study", exact=True).first.wait_for(timeout=60000)
        assert not _sidebar_is_genai(page)
        page.locator("[role=row]", has_text="study").first.locator("a").first.click()
        page.wait_for_url("**/runs/*", timeout=30000)
        page.get_by_text("Overview").first.wait_for(timeout=30000)
        assert _sidebar_is_genai(page), "MLflow keeps the view now: update README.md"
        # The sidebar's switch: the view holds across the click.
        page.goto(f"{exp}/runs")
        page.get_by_text("study", exact=True).first.wait_for(timeout=60000)
        page.get_by_text("Model training", exact=True).first.click()
        page.wait_for_url("**workflowType=machine_learning**", timeout=30000)
        page.locator("[role=row]", has_text="study").first.locator("a").first.click()
        page.wait_for_url("**/runs/*", timeout=30000)
        page.get_by_text("Overview").first.wait_for(timeout=30000)
        assert not _sidebar_is_genai(page)
        browser.close()
