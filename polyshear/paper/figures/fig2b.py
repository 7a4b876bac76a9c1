"""Fig. 2b: the mean nonaffine vector field around reference disks 2.0 ≤ R_i ≤ 2.8 (α = 10)."""

from __future__ import annotations

import numpy as np

from polyshear.paper import style
from polyshear.paper.figures import common
from polyshear.paper.presets import BROADEST
from polyshear.paper.scenes import Scene

LOWER = 2.0
MAX_ARROWS = 24  # per side; finer grids are merged 2×2 (count-weighted) for legibility


def needs(settings):
    return common.need_results(BROADEST)


def _merge(sum_x, sum_y, count):
    """Count-weighted 2×2 merge of a field given as sums and counts (…, n, n)."""
    n = count.shape[-1] // 2 * 2
    s = lambda a: a[:n, :n].reshape(n // 2, 2, n // 2, 2).sum(axis=(1, 3))  # noqa: E731
    return s(sum_x), s(sum_y), s(count)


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
    count = res["flow_count"].values[k].astype(float)
    fx, fy = np.nan_to_num(res["flow_x"].values[k]), np.nan_to_num(res["flow_y"].values[k])
    edges = np.concatenate([res["x_lower"].values, res["x_upper"].values[-1:]])
    sx, sy = fx * count, fy * count
    while count.shape[0] > MAX_ARROWS:
        sx, sy, count = _merge(sx, sy, count)
        edges = edges[::2][: count.shape[0] + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        fx, fy = sx / count, sy / count
    c = 0.5 * (edges[1:] + edges[:-1])
    X, Y = np.meshgrid(c, c, indexing="ij")
    ok = count > 0
    mag = np.hypot(fx[ok], fy[ok])
    scale = np.percentile(mag, 95) / (0.9 * (c[1] - c[0])) if mag.size and np.percentile(mag, 95) > 0 else 1.0
    q = ax.quiver(X[ok], Y[ok], fx[ok], fy[ok], mag, cmap="viridis", angles="xy", scale_units="xy", scale=scale,
                  width=0.004)
    fig.colorbar(q, ax=ax, shrink=0.8, label="|⟨Δr_NA⟩| / ⟨R⟩")
    common.around_reference(ax, float(res["reference_radius_mean"].values[k]), edges[0], edges[-1])
    ax.set_xlabel("x / ⟨R⟩")
    ax.set_ylabel("y / ⟨R⟩")
    ax.set_title(f"⟨Δr_NA⟩(x, y) around 2.0 ≤ R_i ≤ 2.8 (α = 10, {int(res['reference_disk_count'][k])} references)")
    return fig


SCENE = Scene("fig2b", "Fig. 2b: nonaffine vector field around 2.0 <= R_i <= 2.8 (alpha = 10)", draw, needs)
