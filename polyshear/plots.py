"""Plots of a results Dataset, the same functions that draw the paper's figures.

    res = ds.polyshear.analyze()          # or xr.open_dataset("results.nc")
    ax = res.polyshear.plot_msd()         # ⟨Δr²_NA⟩ versus R with error bars (Fig. 2a)
    res.polyshear.plot_flow("2-2.8")      # the flow field around references (Fig. 2b / 3)
    res.polyshear.plot_a2()               # far-field ⟨A₂⟩ versus R, fit and R* (Fig. 4b)

Each function takes a results Dataset (``data_schema/results.json``, one run or a pool of
runs), draws on ``ax`` (a new figure's axes if None) and returns the Axes. Error bars are
the between-run errors where the results hold finite ``*_error_between_runs`` (a pool of 3
or more runs), else the within-run block-jackknife errors; the default label says which.
matplotlib is imported inside the functions, so importing this module costs nothing.
"""

from __future__ import annotations

import numpy as np

from polyshear.errors import InputError

RESULTS_TAG = "polyshear-results/"
MAX_ARROWS = 24  # arrows per side of a quiver; finer grids are merged 2×2 (count-weighted)


def check_results(res, *variables: str) -> None:
    """Raise `InputError` unless ``res`` is a results Dataset holding ``variables``.

    Parameters
    ----------
    res : xarray.Dataset
        The Dataset to check.
    *variables : str
        Variables the caller will draw.

    Returns
    -------
    None
    """
    tag = str(getattr(res, "attrs", {}).get("schema", ""))
    if not tag.startswith(RESULTS_TAG):
        kind = "a trajectory" if tag.startswith("polyshear-trajectory/") else f"schema {tag or 'none'!r}"
        raise InputError(f"plots need a results Dataset (ds.polyshear.analyze() or a results file), got {kind}")
    missing = [v for v in variables if v not in res.variables]
    if missing:
        raise InputError(f"these results have no {', '.join(missing)}")


def error_bars(res, var: str) -> tuple[np.ndarray, str]:
    """The error bars of ``var`` and their kind.

    Parameters
    ----------
    res : xarray.Dataset
        Results (one run or pooled runs).
    var : str
        A results variable with a ``{var}_error`` (e.g. ``msd``, ``a2_far``, ``rstar``).

    Returns
    -------
    errors : numpy.ndarray
        ``{var}_error_between_runs`` where it has a finite value (3 or more runs pooled),
        else ``{var}_error`` (block jackknife within runs).
    kind : str
        ``"between-run"`` or ``"within-run"``.
    """
    between = res.get(f"{var}_error_between_runs")
    if between is not None and np.isfinite(between.values).any():
        return np.asarray(between.values, dtype=float), "between-run"
    return np.asarray(res[f"{var}_error"].values, dtype=float), "within-run"


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.subplots()[1]
    return ax


def _runs(res) -> str:
    n = int(res["n_runs"]) if "n_runs" in res.variables else 1
    return f"{n} run{'s' if n != 1 else ''}"


def _label(res, var: str) -> str:
    return f"{_runs(res)}, {error_bars(res, var)[1]} errors"


def _log_radius_axis(ax):
    """Log x axis of radii with plain labels at 0.5, 1, 2, 3, 5, 10 (those inside the limits show)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator([0.5, 1, 2, 3, 5, 10]))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _radius_curve(res, var: str, ax, label, kwargs):
    check_results(res, var, f"{var}_error", "radius_mean")
    ax = _axes(ax)
    x, y = np.asarray(res["radius_mean"].values, float), np.asarray(res[var].values, float)
    err, _ = error_bars(res, var)
    ok = np.isfinite(x) & np.isfinite(y)
    kw = dict(marker="o", linestyle="-", label=_label(res, var) if label is None else label)
    kw.update(kwargs)
    ax.errorbar(x[ok], y[ok], yerr=np.where(np.isfinite(err[ok]), err[ok], 0.0), **kw)
    ax.set_xlabel(res["radius_mean"].attrs.get("long_name", "R / ⟨R⟩"))
    ax.set_ylabel(res[var].attrs.get("long_name", var))
    return ax


def plot_msd(res, ax=None, var: str = "msd", log: bool = True, label: str | None = None, **kwargs):
    """⟨Δr²_NA⟩ (or another per-radius-bin variable) versus the bins' mean radius, with error bars.

    Parameters
    ----------
    res : xarray.Dataset
        Results of `polyshear.analysis.analyze` (one run or pooled runs).
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new figure).
    var : str
        ``"msd"`` (paper Fig. 2a) or ``"d2min"``, any radius-bin variable with an ``_error``.
    log : bool
        Logarithmic axes, as in the paper.
    label : str, optional
        Legend entry (default: the number of runs and the kind of error bars).
    **kwargs
        Passed to `matplotlib.axes.Axes.errorbar` (``color``, ``marker``, ...).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one point per radius bin with a finite value; the error bars are
        between runs where the results hold them (finite), else within runs.
    """
    ax = _radius_curve(res, var, ax, label, kwargs)
    if log:
        _log_radius_axis(ax)
        ax.set_yscale("log")
    return ax


def plot_a2(res, ax=None, fit: bool = True, label: str | None = None, **kwargs):
    """Far-field ⟨A₂⟩ versus the reference radius, with the quadratic fit and R* (paper Fig. 4b).

    Parameters
    ----------
    res : xarray.Dataset
        Results (one run or pooled runs).
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new figure).
    fit : bool
        Also draw the fit ``rstar_fit_coefficients`` and mark its zero crossing R* on the
        axis (if finite).
    label : str, optional
        Legend entry (default: the number of runs and the kind of error bars).
    **kwargs
        Passed to `matplotlib.axes.Axes.errorbar`.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, one point per radius bin with a finite ⟨A₂,far⟩, a horizontal line at 0.
    """
    kwargs = {"linestyle": "none", **kwargs}
    ax = _radius_curve(res, "a2_far", ax, label, kwargs)
    color = ax.containers[-1].lines[0].get_color()
    if fit:
        r = np.asarray(res["radius_mean"].values, float)
        coef = np.asarray(res["rstar_fit_coefficients"].values, float)
        if np.all(np.isfinite(coef)) and np.isfinite(r).sum() >= 2:
            grid = np.linspace(np.nanmin(r), np.nanmax(r), 100)
            ax.plot(grid, np.polyval(coef, grid), color=color, linewidth=0.8)
        rstar = float(res["rstar"])
        if np.isfinite(rstar):
            ax.plot([rstar], [0.0], marker="|", markersize=9, color=color)
    if not any(line.get_gid() == "polyshear-zero" for line in ax.lines):
        ax.axhline(0, color="0.5", linewidth=0.5, gid="polyshear-zero")
    _log_radius_axis(ax)
    return ax


def reference_index(res, reference) -> int:
    """The index along ``reference`` of a reference range.

    Parameters
    ----------
    res : xarray.Dataset
        Results.
    reference : str, float, (float, float) or None
        The range's label (``"2-2.8"``, as in ``res.reference``), its lower edge, its
        (lower, upper) edges, or None for the first range.

    Returns
    -------
    int
        The index; `InputError` naming the ranges the results hold if none matches.
    """
    check_results(res, "reference_lower", "reference_upper")
    labels = [str(v) for v in res["reference"].values]
    lows = np.asarray(res["reference_lower"].values, float)
    highs = np.asarray(res["reference_upper"].values, float)
    if reference is None and labels:
        return 0
    if isinstance(reference, str):
        hits = [k for k, v in enumerate(labels) if v == reference]
    elif np.ndim(reference) == 1 and len(reference) == 2:
        hits = np.nonzero(np.isclose(lows, reference[0]) & np.isclose(highs, reference[1]))[0].tolist()
    elif np.ndim(reference) == 0 and reference is not None:
        hits = np.nonzero(np.isclose(lows, float(reference)))[0].tolist()
    else:
        hits = []
    if not hits:
        raise InputError(f"no reference range {reference!r} in these results (they hold {', '.join(labels) or 'none'})")
    return int(hits[0])


def reference_disk(ax, radius: float, **kwargs):
    """A grey disk of ``radius`` at the origin: the mean reference disk of a flow field.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    radius : float
        In ⟨R⟩.
    **kwargs
        Passed to `matplotlib.patches.Circle`.

    Returns
    -------
    matplotlib.patches.Circle
        The patch added.
    """
    from matplotlib.patches import Circle

    kw = dict(facecolor="0.85", edgecolor="0.3", linewidth=0.6, zorder=3)
    kw.update(kwargs)
    return ax.add_patch(Circle((0.0, 0.0), radius, **kw))


def _merge(sum_x, sum_y, count):
    """Count-weighted 2×2 merge of a field given as sums and counts (n, n)."""
    n = count.shape[-1] // 2 * 2
    s = lambda a: a[:n, :n].reshape(n // 2, 2, n // 2, 2).sum(axis=(1, 3))  # noqa: E731
    return s(sum_x), s(sum_y), s(count)


def _arrows(res, k: int, ax, max_arrows, colorbar: bool):
    count = np.asarray(res["flow_count"].values[k], float)
    fx, fy = np.nan_to_num(res["flow_x"].values[k]), np.nan_to_num(res["flow_y"].values[k])
    edges = np.concatenate([res["x_lower"].values, res["x_upper"].values[-1:]])
    sx, sy = fx * count, fy * count
    while max_arrows and count.shape[0] > max_arrows:
        sx, sy, count = _merge(sx, sy, count)
        edges = edges[::2][: count.shape[0] + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        fx, fy = sx / count, sy / count
    c = 0.5 * (edges[1:] + edges[:-1])
    X, Y = np.meshgrid(c, c, indexing="ij")
    ok = count > 0
    mag = np.hypot(fx[ok], fy[ok])
    top = np.percentile(mag, 95) if mag.size else 0.0
    scale = top / (0.9 * (c[1] - c[0])) if top > 0 else 1.0  # the 95th-percentile arrow spans 0.9 bins
    q = ax.quiver(X[ok], Y[ok], fx[ok], fy[ok], mag, cmap="viridis", angles="xy", scale_units="xy", scale=scale,
                  width=0.004)
    if colorbar:
        ax.figure.colorbar(q, ax=ax, shrink=0.8, label="|⟨Δr_NA⟩| / ⟨R⟩")
    return edges[0], edges[-1]


def _radial(res, k: int, ax, shown_r, colorbar: bool):
    r_e = np.concatenate([res["r_lower"].values, res["r_upper"].values[-1:]])
    t_e = np.concatenate([res["theta_lower"].values, res["theta_upper"].values[-1:]])
    if shown_r is not None:
        r_e = r_e[r_e <= shown_r + 1e-9]
    field = np.asarray(res["radial_flow"].values[k], float)[: r_e.size - 1]
    R, T = np.meshgrid(r_e, t_e, indexing="ij")
    lim = np.nanpercentile(np.abs(field), 98) if np.isfinite(field).any() else 1.0
    mesh = ax.pcolormesh(R * np.cos(T), R * np.sin(T), np.ma.masked_invalid(field), cmap="RdBu_r",
                         vmin=-lim, vmax=lim, shading="flat", rasterized=True)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, shrink=0.85, label="⟨Δr_NA·r̂⟩ / ⟨R⟩", format="%.1e")
    return -r_e[-1], r_e[-1]


def plot_flow(res, reference=None, ax=None, kind: str = "arrows", max_arrows: int | None = MAX_ARROWS,
              shown_r: float | None = None, colorbar: bool = True):
    """The mean nonaffine flow around reference disks of one radius range (paper Figs. 2b and 3).

    Parameters
    ----------
    res : xarray.Dataset
        Results (one run or pooled runs).
    reference : str, float, (float, float) or None
        The reference range (`reference_index`): label ``"2-2.8"``, lower edge, (lower,
        upper), or None for the first.
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new figure).
    kind : {"arrows", "radial"}
        ``"arrows"``: the vector field ⟨Δr_NA⟩(x, y) (``flow_x``, ``flow_y``) as a quiver
        coloured by magnitude (Fig. 2b); ``"radial"``: the radial component
        ⟨Δr_NA·r̂⟩(r, θ) (``radial_flow``) as a colour map, red outward (Fig. 3).
    max_arrows : int or None
        Arrows: merge the (x, y) bins 2×2 (count-weighted) until at most this many per
        side; None keeps every bin.
    shown_r : float, optional
        Radial: the largest distance drawn (default: the results' ``r_max``).
    colorbar : bool
        Add a colour bar beside ``ax``.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``: one arrow per (merged) bin holding pairs, or one cell per (r, θ) bin, the
        mean reference disk in grey at the origin, equal aspect.
    """
    if kind not in ("arrows", "radial"):
        raise InputError(f"kind must be 'arrows' or 'radial' (got {kind!r})")
    need = ("flow_x", "flow_y", "flow_count", "x_lower") if kind == "arrows" else ("radial_flow", "r_lower")
    check_results(res, *need)
    k = reference_index(res, reference)
    ax = _axes(ax)
    if kind == "arrows":
        lo, hi = _arrows(res, k, ax, max_arrows, colorbar)
        reference_disk(ax, float(res["reference_radius_mean"].values[k]))
    else:
        lo, hi = _radial(res, k, ax, shown_r, colorbar)
        reference_disk(ax, float(res["reference_radius_mean"].values[k]), facecolor="none")
    ax.set_aspect("equal")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("x / ⟨R⟩")
    ax.set_ylabel("y / ⟨R⟩")
    ax.set_title(f"{str(res['reference'].values[k])}: {int(res['reference_disk_count'].values[k])} reference disks, "
                 f"{_runs(res)}")
    return ax


__all__ = ["check_results", "error_bars", "plot_a2", "plot_flow", "plot_msd", "reference_disk", "reference_index"]
