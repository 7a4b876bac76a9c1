"""Fig. 5 (the published version's energy result): the dissipation rate per unit area
versus δ at the paper's φ and at a fixed distance above each system's φ_c, and the
dissipation per disk versus R."""

from __future__ import annotations

import numpy as np

from polyshear import sizes
from polyshear.paper import energy, style
from polyshear.paper.figures import common
from polyshear.paper.presets import SYSTEMS
from polyshear.paper.scenes import Scene


def needs(settings):
    return energy.needs(settings, common.ALL_SYSTEMS)


def records(results, system: str, which: str) -> list[dict]:
    """The dissipation records of ``system``'s runs at ``which`` ("fixed_phi" or "fixed_distance")."""
    prefix = f"{system}/{which}/"
    return [r.data for name, r in results.items() if name.startswith(prefix)]


def draw(results, settings):
    """(a) Mean dissipation rate per unit area, contact plus background drag, of every
    system against its δ: filled markers at the runs' φ (the paper's 0.93), open markers at
    φ = φ_c + ``jamming_distance`` with φ_c measured per system (`polyshear.jamming`);
    error bars between runs where 3 or more seeds are pooled, else within-run (the title
    says which). (b) Dissipation per disk versus R at the runs' φ, each system in its
    colour. Units k⟨R⟩/τ per ⟨R⟩² and per disk."""
    fig, (ax, bx) = style.figure(style.WIDE, 2.6, ncols=2, gridspec_kw=dict(wspace=0.35))
    kinds = set()
    for system in common.ALL_SYSTEMS:
        s = SYSTEMS[system]
        delta = sizes.moments(s.distribution, s.alpha)["delta"]
        for which, face, offset in (("fixed_phi", None, 0.0), ("fixed_distance", "none", 0.004)):
            p = energy.pooled(records(results, system, which))
            if p["value"] is None:
                continue
            kinds.add(p["error"].split(" (")[0])
            ax.errorbar([delta + offset], [p["value"]], yerr=[p["uncertainty"] or 0.0], color=style.COLORS[system],
                        marker=style.MARKERS[system], markerfacecolor=face, linestyle="none")
        prof = energy.by_radius(records(results, system, "fixed_phi"))
        if prof:
            r, d = np.array(prof["radius_mean"], dtype=float), np.array(prof["per_disk"], dtype=float)
            e = np.nan_to_num(np.array(prof["error"], dtype=float))
            ok = np.isfinite(r) & np.isfinite(d) & (d > 0)
            bx.errorbar(r[ok], d[ok], yerr=e[ok], color=style.COLORS[system], marker=style.MARKERS[system],
                        markersize=3, label=s.label, markerfacecolor="none" if system == "bidisperse" else None)
    ax.plot([], [], "ko", label=f"φ = {settings.phi:g}")
    ax.plot([], [], "ko", markerfacecolor="none", label=f"φ = φ_c + {settings.jamming_distance:g}")
    ax.legend(loc="best")
    ax.set_xlabel("δ")
    ax.set_ylabel("dissipation rate per area [k/τ]")
    if kinds:
        ax.set_title("errors: " + " / ".join(sorted(kinds)), fontsize=7)
    bx.set_xscale("log")
    if bx.get_legend_handles_labels()[0]:
        bx.set_yscale("log")
    common.log_radius_axis(bx)
    bx.set_xlabel("R / ⟨R⟩")
    bx.set_ylabel("dissipation per disk [k⟨R⟩/τ]")
    if bx.get_legend_handles_labels()[0]:
        bx.legend(loc="lower left", fontsize=6, ncol=2)
    else:  # a synthetic source has no energy variables
        for a in (ax, bx):
            a.text(0.5, 0.5, "no energy data in these runs", transform=a.transAxes, ha="center", fontsize=7)
    return fig


SCENE = Scene("fig5", "Fig. 5: dissipation rate versus delta at fixed phi and fixed phi - phi_c; per disk versus R",
              draw, needs)
