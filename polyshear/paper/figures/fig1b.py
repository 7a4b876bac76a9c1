"""Fig. 1b, drawn from data: the mean flow (affine + nonaffine) around large disks."""

from __future__ import annotations

import numpy as np

from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Scene

LOWER = 2.0  # the reference range 2.0 <= R_i <= 2.8


def needs(settings):
    return common.need_results(BROADEST)


def draw(results, settings):
    """Paper Fig. 1b (a sketch in the paper, measured here): streamlines of the mean
    displacement over one window Δγ of disks at (x, y) from a reference disk with
    2.0 ≤ R_i ≤ 2.8 (α = 10), in the reference's co-moving frame: the affine part
    Δγ·y x̂ plus the measured mean nonaffine field of Fig. 2b. Colour: the nonaffine
    part's magnitude, which shows where disks detour around the large reference."""
    res = results[BROADEST].data
    fig, ax = style.figure(style.COLUMN, style.COLUMN)
    k = common.reference_index(res, LOWER)
    if k is None:
        common.no_data(ax, "no reference disks with 2.0 ≤ R ≤ 2.8 in this run")
        return fig
    x, y = res["x"].values, res["y"].values
    fx = np.nan_to_num(res["flow_x"].values[k].T)  # (y, x) for streamplot
    fy = np.nan_to_num(res["flow_y"].values[k].T)
    window = float(res.attrs["window"])
    ux = window * y[:, None] + fx
    speed = np.hypot(fx, fy)
    from matplotlib.colors import Normalize

    top = np.percentile(speed[speed > 0], 95) if np.any(speed > 0) else 1.0  # a few edge bins would set the scale
    strm = ax.streamplot(x, y, ux, fy, color=speed, cmap="magma_r", norm=Normalize(0.0, top), density=1.2,
                         linewidth=0.7, arrowsize=0.6)
    fig.colorbar(strm.lines, ax=ax, shrink=0.8, label="|⟨Δr_NA⟩| / ⟨R⟩")
    common.around_reference(ax, float(res["reference_radius_mean"].values[k]), x[0], x[-1])
    ax.set_xlabel("x / ⟨R⟩ (flow)")
    ax.set_ylabel("y / ⟨R⟩ (gradient)")
    ax.set_title(f"mean flow around 2.0 ≤ R_i ≤ 2.8 (α = 10), Δγ = {window:g}")
    return fig


SCENE = Scene("fig1b", "Fig. 1b: mean affine + nonaffine flow around large disks (from data)", draw, needs)
