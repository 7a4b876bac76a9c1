"""Fig. 2a: ⟨Δr²_NA⟩ versus R for every system, with the power-law fit at α = 10."""

from __future__ import annotations

import numpy as np

from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Scene


def needs(settings):
    return common.need_results(*common.ALL_SYSTEMS)


def draw(results, settings):
    """Paper Fig. 2a: the mean squared nonaffine displacement over one window Δγ versus
    disk radius R (bins' mean radius; error bars between runs where 3 or more seeds are
    pooled, else block-jackknife within-run errors, said in the title), α = 2, 3, 4, 5, 10
    and the bidisperse system (black diamonds); dashed: the fit ⟨Δr²_NA⟩ = a R^β at
    α = 10 (paper: β = −0.18), its error of the same kind."""
    fig, ax = style.figure()
    for system in common.ALL_SYSTEMS:
        common.errorbar_curve(ax, results[system].data, "msd", system)
    res = results[BROADEST].data
    beta, a = float(res["beta"]), float(res["msd_prefactor"])
    err = float(common.error_bars(res, "beta")[0])
    if np.isfinite(beta):
        r = res["radius_mean"].values
        r = np.geomspace(np.nanmin(r), np.nanmax(r), 50)
        ax.plot(r, a * r**beta, "--", color=style.COLORS[BROADEST], linewidth=0.8,
                label=f"fit: β = {beta:.3f} ± {err:.3f}")
    common.log_radius_axis(ax)
    ax.set_yscale("log")
    ax.set_xlabel("R / ⟨R⟩")
    ax.set_ylabel("⟨Δr²_NA⟩ / ⟨R⟩²")
    kinds = {common.error_bars(results[s].data, "msd")[1] for s in common.ALL_SYSTEMS}
    ax.set_title(f"nonaffine motion over Δγ = {float(res.attrs['window']):g}\n"
                 f"errors: {' / '.join(sorted(kinds))}", fontsize="small")
    low, high = ax.get_ylim()
    ax.set_ylim(low / 1.15, high)  # room below the curves, which fall to the lower right
    ax.legend(loc="lower left", fontsize="small")
    return fig


SCENE = Scene("fig2a", "Fig. 2a: <dr_NA^2> versus R, all systems, beta fit", draw, needs)
