"""Matplotlib set-up shared by the report's figures (headless, the ``report`` extra)."""

from __future__ import annotations


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path) -> str:
    """Save ``fig`` as a PNG at ``path`` and close it; returns the file name."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return str(path.name if hasattr(path, "name") else path)
