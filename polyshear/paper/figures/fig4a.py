"""Fig. 4a: A₂(R_i, r) versus r for several reference radii R_i (α = 10)."""

from __future__ import annotations

import matplotlib
import numpy as np

from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Scene

CURVES = 6  # radius bins shown, spread over those with data


def needs(settings):
    return common.need_results(BROADEST)


def draw(results, settings):
    """Paper Fig. 4a: the amplitude A₂ of the least-squares fit A₂ cos 2θ to the radial
    nonaffine field at distance r from references in several radius bins (α = 10; light
    pink smallest to dark purple largest; block-jackknife errors). A₂ < 0 (large disks):
    outward along the compressive directions; the smallest disks: A₂ > 0 over most r."""
    res = results[BROADEST].data
    fig, ax = style.figure()
    a2, err = res["size_a2"].values, res["size_a2_jackknife_error"].values
    with_data = np.nonzero(np.isfinite(a2).sum(axis=1) >= 2)[0]
    if with_data.size == 0:
        common.no_data(ax, "no radius bin has an A₂ profile")
        return fig
    shown = with_data[np.unique(np.linspace(0, with_data.size - 1, min(CURVES, with_data.size)).round().astype(int))]
    cmap = matplotlib.colormaps["RdPu"]
    r = res["r"].values
    for j, b in enumerate(shown):
        color = cmap(0.3 + 0.7 * j / max(len(shown) - 1, 1))
        ok = np.isfinite(a2[b])
        ax.errorbar(r[ok], a2[b][ok], yerr=np.nan_to_num(err[b][ok]), color=color, marker="o", markersize=2,
                    label=f"R_i ≈ {float(res['radius_mean'][b]):.2f}")
    ax.axhline(0, color="0.5", linewidth=0.5)
    ax.set_xlabel("r / ⟨R⟩")
    ax.set_ylabel("A₂ / ⟨R⟩")
    ax.set_title("A₂(R_i, r), α = 10")
    ax.legend(ncol=2)
    return fig


SCENE = Scene("fig4a", "Fig. 4a: A2 versus r for several reference radii (alpha = 10)", draw, needs)
