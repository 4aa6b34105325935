"""`snakemake --report` of the small study: it builds, and holds the study's figures with
their captions (real Snakemake, on the session's small study)."""

from __future__ import annotations

import zipfile

import pytest

from conftest import snakemake

# Files the report must hold (the archive keeps their names under report/data/raw/<id>/).
EXPECTED = [
    "contact_sheet.png",
    "walk.gif",
    "frame_0020.png",
    "small_bumps.png",  # trajectories
    "advancement.png",
    "gallery.png",
    "card.md",
    "drops_summary.csv",
    "small_test.png",  # ROC, precision-recall, reliability
    "summary.csv",
    "sweep.csv",
    "learning_curve.png",
    "min.png",  # traversability maps
    "view3d.png",
    "confident_traversable.png",
    "confident_not_traversable.png",
    "false_positives.png",
    "false_negatives.png",
    "small_probe.png",
    "agreement.png",
    "disagreements.csv",
]


def _report(study, name: str) -> None:
    r = snakemake(study, "--configfile", "tests/configs/small.yaml", "--report", name, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]


def test_report_holds_the_figures_with_captions(small_study):
    _report(small_study, "report.zip")
    with zipfile.ZipFile(small_study / "report.zip") as z:
        names = z.namelist()
        data = {n: z.read(n) for n in names if n.endswith(".js") or n.endswith(".html")}
    held = {n.rsplit("/", 1)[-1] for n in names if n.startswith("report/data/raw/")}
    assert set(EXPECTED) <= held, sorted(set(EXPECTED) - held)
    # Each figure is a real image, not an empty placeholder.
    with zipfile.ZipFile(small_study / "report.zip") as z:
        for n in names:
            if n.endswith(".png"):
                assert z.read(n)[:8] == b"\x89PNG\r\n\x1a\n", n
    # The captions are rendered into the report, their config values filled in.
    text = b"".join(data.values()).decode("utf8", "replace")
    captions = ("LayerGradCam", "as hillshade previews", "bottom-right quadrants")
    for words in captions:
        assert words in text, words
    assert "snakemake.config" not in text and "2.0 s window" in text


@pytest.mark.slow
def test_self_contained_html_report_builds(small_study):
    _report(small_study, "report.html")
    html = (small_study / "report.html").read_text()
    # Images travel inside the page as data URIs: one per PNG figure at least.
    assert html.count("data:image/png") >= 10
    for name in ("contact_sheet.png", "agreement.png", "false_positives.png", "walk.gif"):
        assert name in html, name
