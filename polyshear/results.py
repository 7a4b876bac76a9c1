"""The analysis results Dataset, laid out by ``data_schema/results.json``.

`polyshear.analysis.pipeline` computes the numbers (block sums, jackknife errors, fits)
and hands them here by their schema names; this module adds the bin coordinates and
the global attributes, and the schema supplies every dims, ``units`` and ``long_name``
(`polyshear.schema.build`), so a variable is described in one place only.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from polyshear import schema
from polyshear.version import __version__

SIGN_CONVENTION = ("A2 < 0: outward along the compressive directions (upper-left/lower-right for u = rate*y*x),"
                   " inward along the extensional ones")


def coordinates(radius_edges, grid, ranges, rstar_degree: int, n_blocks: int) -> dict:
    """Bin centres and their bounds (radius bins, r, θ, x, y), reference ranges, fit powers, blocks."""
    coords = {}
    for dim, edges in (("radius_bin", radius_edges), ("r", grid.r_edges), ("theta", grid.theta_edges),
                       ("x", grid.xy_edges), ("y", grid.xy_edges)):
        coords.update({dim: 0.5 * (edges[1:] + edges[:-1]), f"{dim}_lower": edges[:-1], f"{dim}_upper": edges[1:],
                       f"{dim}_bounds": np.stack([edges[:-1], edges[1:]], axis=-1)})  # CF cell bounds (dim, nv)
    coords["reference"] = np.array([f"{lo:g}-{hi:g}" for lo, hi in ranges], dtype=str)
    coords["reference_lower"] = np.array([r[0] for r in ranges], dtype=float)
    coords["reference_upper"] = np.array([r[1] for r in ranges], dtype=float)
    coords["power"] = np.arange(rstar_degree, -1, -1)
    coords["block"] = np.arange(n_blocks)
    return coords


def global_attrs(options, n_windows: int, n_blocks: int, trajectory_attrs: dict, source: str = "") -> dict:
    """The analysis options and provenance, then the trajectory's attributes as ``trajectory_*``."""
    grid = asdict(options.grid)
    stride = options.stride or round(options.window / float(trajectory_attrs["record_every"]))
    attrs = dict(
        schema=schema.schema_tag("results"), polyshear_version=__version__, source=str(source),
        title="polyshear analysis results", length_unit="mean disk radius <R>",
        sign_convention=SIGN_CONVENTION,
        affine_term="window-start unwrapped y (paper eq. 1)" if options.affine_y == "start" else "window-mid unwrapped y",
        n_windows=int(n_windows), n_blocks=int(n_blocks),
        window=float(options.window), stride=int(stride),
        affine_y=options.affine_y, relative=int(bool(options.relative)),
        far_offset=float(options.far_offset), far_max=float(options.far_max),
        d2min_factor=float(options.d2min_factor), rstar_degree=int(options.rstar_degree),
        chunk_windows=int(options.chunk_windows),
        r_max=float(grid["r_max"]), n_r=int(grid["n_r"]), n_theta=int(grid["n_theta"]),
        xy_extent=float(grid["xy_extent"]), n_xy=int(grid["n_xy"]),
    )
    for key, val in trajectory_attrs.items():
        attrs[f"trajectory_{key}"] = val
    return attrs


def results_dataset(values: dict, radius_edges, ranges, options, n_windows: int, trajectory_attrs: dict,
                    source: str = "", extra_attrs: dict | None = None):
    """The results Dataset from ``values`` (schema name → array) and the binning of ``options``.

    ``extra_attrs`` adds attributes to a variable (e.g. why R* is missing).
    """
    n_blocks = int(np.shape(values["block_windows"])[0])
    coords = coordinates(radius_edges, options.grid, ranges, options.rstar_degree, n_blocks)
    attrs = global_attrs(options, n_windows, n_blocks, trajectory_attrs, source)
    return schema.build("results", values, coords, attrs, extra_attrs)
