"""Small drawing helpers shared by the figure modules (no computation beyond indexing)."""

from __future__ import annotations

import numpy as np

from polyshear import plots
from polyshear.paper import style
from polyshear.paper.presets import SYSTEMS
from polyshear.paper.scenes import Need

ALL_SYSTEMS = tuple(SYSTEMS)


def need_results(*systems: str) -> tuple[Need, ...]:
    """One `Need` of the full results Dataset per system, named by the system."""
    return tuple(Need(s, "results", s) for s in systems)


def reference_index(res, lower: float | None = None, which: int | None = None) -> int | None:
    """Index of the named reference range starting at ``lower`` (or the ``which``-th); None if absent."""
    lows = np.asarray(res["reference_lower"].values, dtype=float)
    if which is not None:
        return which if which < lows.size else None
    hits = np.nonzero(np.isclose(lows, lower))[0]
    return int(hits[0]) if hits.size else None


def error_bars(res, var: str) -> tuple[np.ndarray, str]:
    """(error of ``var``, "between-run" or "within-run"): `polyshear.plots.error_bars`."""
    return plots.error_bars(res, var)


def system_style(system: str, **kwargs) -> dict:
    """Colour, marker and legend label of ``system`` (Fig. 2a's), updated by ``kwargs``."""
    kw = dict(color=style.COLORS[system], marker=style.MARKERS[system], linestyle="-",
              label=SYSTEMS[system].label)
    if system == "bidisperse":
        kw.update(linestyle="none", markerfacecolor="none", markersize=5)
    kw.update(kwargs)
    return kw


def errorbar_curve(ax, res, var: str, system: str, **kwargs):
    """``var`` versus the bins' mean radius with its error (`polyshear.plots.plot_msd`), in the system's colour."""
    return plots.plot_msd(res, ax=ax, var=var, **system_style(system, **kwargs))


def log_radius_axis(ax):
    """Log x axis of radii with plain tick labels (0.5, 1, 2, 5)."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks([t for t in (0.5, 1, 2, 3, 5) if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]])


def around_reference(ax, radius: float, lower: float, upper: float):
    """Square axes centred on a reference disk of ``radius`` drawn at the origin."""
    plots.reference_disk(ax, radius)
    ax.set_aspect("equal")
    ax.set_xlim(lower, upper)
    ax.set_ylim(lower, upper)


def no_data(ax, text: str):
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=7, color="0.4", wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def emptiest_box(ax, points, boxes):
    """The box (axes fractions [x0, y0, width, height]) holding the fewest of ``points``
    ((x, y) in data coordinates), the first of equals: where an inset hides least."""
    xy = ax.transLimits.transform(ax.transScale.transform(np.asarray(points, dtype=float)))
    inside = [np.sum((xy[:, 0] >= x0) & (xy[:, 0] <= x0 + w) & (xy[:, 1] >= y0) & (xy[:, 1] <= y0 + h))
              for x0, y0, w, h in boxes]
    return boxes[int(np.argmin(inside))]
