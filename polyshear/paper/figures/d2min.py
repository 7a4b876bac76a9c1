"""The D²_min counterpart of Fig. 2a: ⟨D²_min⟩ versus R for every system."""

from __future__ import annotations

from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.scenes import Scene


def needs(settings):
    return common.need_results(*common.ALL_SYSTEMS)


def draw(results, settings):
    """The paper's remark that D²_min (Falk & Langer 1998) gives the same picture as
    Fig. 2a: mean D²_min per neighbour (size-aware neighbours |d| < 1.2 (R_i + R_j),
    divided by the neighbour count) over one window versus R, every system, with
    block-jackknife errors."""
    fig, ax = style.figure()
    for system in common.ALL_SYSTEMS:
        common.errorbar_curve(ax, results[system].data, "d2min", system)
    common.log_radius_axis(ax)
    ax.set_yscale("log")
    ax.set_xlabel("R / ⟨R⟩")
    ax.set_ylabel("⟨D²_min⟩ / ⟨R⟩²")
    ax.set_title(f"D²_min over Δγ = {float(results['alpha10'].data.attrs['window']):g}")
    ax.legend(ncol=2)
    return fig


SCENE = Scene("d2min", "D2min counterpart of Fig. 2a: <D2min> versus R, all systems", draw, needs)
