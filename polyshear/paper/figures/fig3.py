"""Fig. 3: colour maps of the radial nonaffine field Δr_NA·r̂ around four reference classes."""

from __future__ import annotations

import numpy as np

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
        r_e = np.concatenate([res["r_lower"].values, res["r_upper"].values[-1:]])
        t_e = np.concatenate([res["theta_lower"].values, res["theta_upper"].values[-1:]])
        keep = r_e <= SHOWN_R + 1e-9
        r_e = r_e[keep]
        field = res["radial_flow"].values[k][: r_e.size - 1]
        R, T = np.meshgrid(r_e, t_e, indexing="ij")
        lim = np.nanpercentile(np.abs(field), 98) if np.isfinite(field).any() else 1.0
        mesh = ax.pcolormesh(R * np.cos(T), R * np.sin(T), np.ma.masked_invalid(field), cmap=style.DIVERGING,
                             vmin=-lim, vmax=lim, shading="flat", rasterized=True)
        fig.colorbar(mesh, ax=ax, shrink=0.85, label="⟨Δr_NA·r̂⟩ / ⟨R⟩", format="%.1e")
        common.reference_disk(ax, float(res["reference_radius_mean"].values[k]), facecolor="none")
        ax.set_aspect("equal")
        ax.set_xlim(-r_e[-1], r_e[-1])
        ax.set_ylim(-r_e[-1], r_e[-1])
        ax.set_title(f"{title}\n({int(res['reference_disk_count'][k])} reference disks)")
        ax.set_xlabel("x / ⟨R⟩")
        ax.set_ylabel("y / ⟨R⟩")
    fig.tight_layout()
    return fig


SCENE = Scene("fig3", "Fig. 3: radial nonaffine field, four reference classes", draw, needs)
