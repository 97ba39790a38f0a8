"""Matplotlib for the rig's files: the headless backend, loaded on first use, and one way to save."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (imported late: most commands draw nothing)."""
    from hil.extras import require

    matplotlib = require("matplotlib", "report", "drawing figures")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path, layout: bool = True) -> Path:
    """Lay ``fig`` out (unless the caller did), write it to ``path`` at 110 dpi and free it."""
    if layout:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return path
