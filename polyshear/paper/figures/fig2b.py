"""Fig. 2b: the mean nonaffine vector field around reference disks 2.0 ≤ R_i ≤ 2.8 (α = 10)."""

from __future__ import annotations

from polyshear import plots
from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Scene

LOWER = 2.0
MAX_ARROWS = 24  # per side; finer grids are merged 2×2 (count-weighted) for legibility


def needs(settings):
    return common.need_results(BROADEST)


def draw(results, settings):
    """Paper Fig. 2b: the mean nonaffine displacement ⟨Δr_NA,j⟩ of disks j at relative
    position (x, y) from a reference disk i with 2.0 ≤ R_i ≤ 2.8 (α = 10), averaged over
    references and windows (arrows, magnified; grey disk: the mean reference radius).
    Expected: outward along the compressive directions (upper left, lower right), inward
    along the extensional ones."""
    res = results[BROADEST].data
    fig, ax = style.figure(style.COLUMN, style.COLUMN)
    k = common.reference_index(res, LOWER)
    if k is None:
        common.no_data(ax, "no reference disks with 2.0 ≤ R ≤ 2.8 in this run")
        return fig
    plots.plot_flow(res, str(res["reference"].values[k]), ax=ax, kind="arrows", max_arrows=MAX_ARROWS)
    ax.set_xlabel("x / ⟨R⟩")
    ax.set_ylabel("y / ⟨R⟩")
    ax.set_title(f"⟨Δr_NA⟩(x, y) around 2.0 ≤ R_i ≤ 2.8 (α = 10, {int(res['reference_disk_count'][k])} references)")
    return fig


SCENE = Scene("fig2b", "Fig. 2b: nonaffine vector field around 2.0 <= R_i <= 2.8 (alpha = 10)", draw, needs)
