"""The one matplotlib style of every figure, the system colours, and atomic saving.

Colours follow the paper's Fig. 2a: α = 2 (blue, top curve) through α = 10 (purple,
bottom), bidisperse black diamonds. Figures are drawn with the Agg backend (no screen).
"""

from __future__ import annotations

import contextlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from polyshear.version import __version__  # noqa: E402
from polyshear.paper import cache  # noqa: E402

RC = {
    "figure.dpi": 150,
    "savefig.dpi": 200,
    "font.size": 8,
    "axes.labelsize": 8,
    "axes.titlesize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "axes.linewidth": 0.6,
    "errorbar.capsize": 1.5,
    "legend.frameon": False,
    "savefig.bbox": "tight",
    "pdf.fonttype": 42,
}

COLORS = {
    "alpha2": "#1f4e9c",
    "alpha3": "#2a9d8f",
    "alpha4": "#8ab733",
    "alpha5": "#e07b39",
    "alpha10": "#6a2c91",
    "bidisperse": "black",
}
MARKERS = {"alpha2": "o", "alpha3": "s", "alpha4": "^", "alpha5": "v", "alpha10": "o", "bidisperse": "D"}
DIVERGING = "RdBu_r"  # outward (positive radial motion) light red, inward dark blue

COLUMN = 3.4  # inches, one journal column
WIDE = 7.0


@contextlib.contextmanager
def paper_style():
    with plt.rc_context(RC):
        yield


def figure(width=COLUMN, height=2.6, **kwargs):
    """A new figure and axes in the shared style (call inside `paper_style`)."""
    return plt.subplots(figsize=(width, height), **kwargs)


def save(fig, path_png, path_pdf, provenance: dict) -> None:
    """Write ``fig`` as PNG and PDF atomically, with provenance in the metadata."""
    meta = dict(provenance)
    description = cache.canonical_json(meta)
    for path, fmt, md in (
        (path_png, "png", {"Software": f"polyshear {__version__}", "Description": description}),
        (path_pdf, "pdf", {"Creator": f"polyshear {__version__}", "Subject": description}),
    ):
        with cache.atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, metadata=md)
    plt.close(fig)
