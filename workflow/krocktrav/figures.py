"""The package's one way to draw and save a figure: matplotlib's pyplot on the Agg backend
(no display needed) and a PNG written atomically (`krocktrav.files.atomic_path`: a temporary
beside the target, fsynced, then renamed)."""

from __future__ import annotations

import os


def pyplot():
    """matplotlib.pyplot with the Agg backend, imported on first use (keeps the CLI fast)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike, **savefig_kwargs) -> None:
    """Save `fig` as a PNG at `path` (atomically; `savefig_kwargs` go to `fig.savefig`, dpi
    say), then close it."""
    from krocktrav.files import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", **savefig_kwargs)
    pyplot().close(fig)
