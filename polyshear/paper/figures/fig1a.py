"""Fig. 1a: part of the α = 10 system with arrows of motion over Δγ = 0.005."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle

from polyshear.paper import style
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Need, Scene

REGION = 30.0  # side of the square shown, in <R> (the whole box if smaller)


def needs(settings):
    return (Need("snapshot", "snapshot", BROADEST),)


def draw(results, settings):
    """Paper Fig. 1a: a snapshot of part of the α = 10 packing (disks to scale) with
    arrows of each disk's true displacement over one window Δγ (magnified; the scale is
    in the legend). Were the motion affine, every arrow would be horizontal."""
    snap = results["snapshot"].data
    L = snap.attrs["box_length"]
    side = min(REGION, L)
    lo = 0.5 * (L - side)
    pos, rad = snap["position"].values, snap["radius"].values
    disp = snap["displacement"].values
    inside = np.all((pos >= lo - rad[:, None]) & (pos <= lo + side + rad[:, None]), axis=1)
    fig, ax = style.figure(style.COLUMN, style.COLUMN)
    disks = [Circle(p, r) for p, r in zip(pos[inside], rad[inside])]
    ax.add_collection(PatchCollection(disks, facecolor="0.88", edgecolor="0.35", linewidth=0.3))
    typical = np.percentile(np.hypot(*disp[inside].T), 90) or 1.0
    magnify = 1.5 / typical  # 90th-percentile arrow drawn 1.5 <R> long
    ax.quiver(pos[inside, 0], pos[inside, 1], disp[inside, 0] * magnify, disp[inside, 1] * magnify,
              angles="xy", scale_units="xy", scale=1, color="#e7298a", width=0.004, headwidth=3.5,
              label=f"motion over Δγ = {snap.attrs['window']:g} (×{magnify:.0f})")
    ax.set_xlim(lo, lo + side)
    ax.set_ylim(lo, lo + side)
    ax.set_aspect("equal")
    ax.set_xlabel("x / ⟨R⟩")
    ax.set_ylabel("y / ⟨R⟩")
    ax.set_title(f"α = 10, N = {rad.size}, γ = {snap.attrs['start_strain']:.3f}")
    ax.legend(loc="upper left", bbox_to_anchor=(0, -0.12))
    return fig


SCENE = Scene("fig1a", "Fig. 1a: snapshot of the α = 10 system with arrows of motion", draw, needs)
