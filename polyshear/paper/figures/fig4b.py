"""Fig. 4b with its inset: far-field ⟨A₂⟩ versus R with quadratic fits; R* versus δ."""

from __future__ import annotations

import numpy as np

from polyshear import plots
from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import SYSTEMS
from polyshear.paper.scenes import Scene

MAIN = ("alpha10", "alpha5", "alpha3", "bidisperse")


def needs(settings):
    return common.need_results(*common.ALL_SYSTEMS)


def draw(results, settings):
    """Paper Fig. 4b: the far-field mean ⟨A₂,far⟩ over R_i + far_offset ≤ r ≤ r_max
    versus reference radius for α = 10, 5, 3 (colours of Fig. 2a) and the bidisperse
    system (open diamonds), with the quadratic fits whose zero crossing defines R*
    (marked). Inset: R* versus the polydispersity δ for every system with an R*; systems
    without one are listed. Error bars are between runs where 3 or more seeds are pooled,
    else block-jackknife within-run errors (the inset's title says which). Paper:
    R* ≈ 1.7 at α = 10."""
    fig, ax = style.figure(style.COLUMN, 2.9)
    drawn = []  # points, error bars and fit curves, sampled: what the inset must not hide
    for system in MAIN:
        res = results[system].data
        plots.plot_a2(res, ax=ax, **common.system_style(system, linestyle="none"))
        r, a2 = res["radius_mean"].values, res["a2_far"].values
        err = np.nan_to_num(common.error_bars(res, "a2_far")[0])
        drawn += [(x, y + s) for x, y, e in zip(r, a2, err) for s in np.linspace(-e, e, 9) if np.isfinite(x + y)]
        coef = res["rstar_fit_coefficients"].values
        if np.all(np.isfinite(coef)) and np.isfinite(r).sum() >= 2:
            grid = np.linspace(np.nanmin(r), np.nanmax(r), 100)
            drawn += list(zip(grid, np.polyval(coef, grid)))
    common.log_radius_axis(ax)
    ax.set_xlabel("R / ⟨R⟩")
    ax.set_ylabel("⟨A₂,far⟩ / ⟨R⟩")
    ax.legend(loc="upper left")
    # the legend keeps the upper left; the inset goes to the emptiest of the other corners
    corners = [[0.14, 0.16, 0.3, 0.25], [0.62, 0.16, 0.3, 0.25], [0.47, 0.66, 0.28, 0.25], [0.64, 0.66, 0.28, 0.25]]
    inset = ax.inset_axes(common.emptiest_box(ax, drawn, corners) if drawn else corners[0])
    missing, kinds = [], set()
    for system in common.ALL_SYSTEMS:
        res = results[system].data
        err, kind = common.error_bars(res, "rstar")
        rstar, err = float(res["rstar"]), float(err)
        if not np.isfinite(rstar):
            missing.append(SYSTEMS[system].label)
            continue
        kinds.add(kind)
        inset.errorbar([float(res["delta_analytic"])], [rstar], yerr=[np.nan_to_num(err)], color=style.COLORS[system],
                       marker=style.MARKERS[system], markerfacecolor="none" if system == "bidisperse" else None)
    inset.set_xlabel("δ", labelpad=1)
    inset.set_ylabel("R*", labelpad=1)
    inset.tick_params(labelsize=6)
    title = [f"errors: {' / '.join(sorted(kinds))}"] if kinds else []
    if missing:
        title.append("no R*: " + ", ".join(missing))
    if title:
        inset.set_title("\n".join(title), fontsize=5)
    return fig


SCENE = Scene("fig4b", "Fig. 4b: far-field <A2> versus R with quadratic fits; inset R* versus delta", draw, needs)
