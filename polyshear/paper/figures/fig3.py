"""Fig. 3: colour maps of the radial nonaffine field Δr_NA·r̂ around four reference classes."""

from __future__ import annotations

from polyshear import plots
from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Scene

SHOWN_R = 12.0  # largest distance drawn, in <R>

PANELS = (  # (system, how to find the reference range, title)
    (BROADEST, dict(lower=0.80), "α = 10, 0.80 ≤ R_i ≤ 0.84"),
    (BROADEST, dict(lower=2.0), "α = 10, 2.0 ≤ R_i ≤ 2.8"),
    ("bidisperse", dict(which=0), "bidisperse, small"),
    ("bidisperse", dict(which=1), "bidisperse, large"),
)


def needs(settings):
    return common.need_results(BROADEST, "bidisperse")


def draw(results, settings):
    """Paper Fig. 3: the mean radial component ⟨Δr_NA·r̂⟩ of the nonaffine motion of
    disks at (x, y) from reference disks (light red outward, dark blue inward). Top:
    α = 10 references 0.80–0.84 and 2.0–2.8 (opposite signs expected); bottom: the
    small and large disks of the bidisperse system (rings, a vanishing far field)."""
    fig, axes = style.figure(style.WIDE, style.WIDE * 0.8, nrows=2, ncols=2)
    for ax, (system, where, title) in zip(axes.flat, PANELS):
        res = results[system].data
        k = common.reference_index(res, **where)
        if k is None:
            common.no_data(ax, f"{title}: no reference disks in this run")
            continue
        plots.plot_flow(res, str(res["reference"].values[k]), ax=ax, kind="radial", shown_r=SHOWN_R)
        ax.set_title(f"{title}\n({int(res['reference_disk_count'][k])} reference disks)")
    fig.tight_layout()
    return fig


SCENE = Scene("fig3", "Fig. 3: radial nonaffine field, four reference classes", draw, needs)
