"""Refactors keep behaviour bit for bit: small runs of both models and one `analyze`
hash to the checksums recorded before the change.

Only data are hashed (every data variable and coordinate, names, dtypes and bytes), never
file bytes or attributes, which hold the version and dates. A change that is meant to move
bits (a new solver, a new default) re-records the checksums below and says so in its
commit and in the version number (docs/performance.md, "bit identity").
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import xarray as xr

from polyshear.analysis import AnalysisOptions, FieldGrid, analyze
from polyshear.simulate import run_simulation
from polyshear.spec import SimulationSpec
from polyshear.trajectory import POWER_KEYS, open_trajectory

# observables added after the checksums were recorded: not part of the step's numerics
ADDED = {*POWER_KEYS, *(f"log_{name}" for name in POWER_KEYS)}

RUNS = {
    "contact": SimulationSpec(n=120, alpha=10.0, strain=0.04, transient=0.01, record_every=0.005,
                              dissipation="contact", seed=3),
    "mean-field": SimulationSpec(n=120, alpha=3.0, strain=0.04, transient=0.01, record_every=0.005,
                                 dissipation="mean-field", contact_law="harmonic", seed=5),
    "jacobi": SimulationSpec(n=120, alpha=5.0, strain=0.02, transient=0.01, record_every=0.005,
                             dissipation="contact", preconditioner="jacobi", seed=7),
    # L ≈ 66 <R>: enough blocks that the two-level preconditioner does not fall back to Jacobi
    "two-level": SimulationSpec(n=1000, alpha=10.0, strain=0.012, transient=0.002, record_every=0.005,
                                dissipation="contact", preconditioner="two-level", seed=9),
}
ANALYZED = ("contact", "mean-field")
OPTIONS = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=6.0, n_xy=6),
                          reference_ranges=((1.5, 5.0),), radius_bins=5, far_offset=2.0, far_max=8.0,
                          n_blocks=3)

# trajectories: recorded with polyshear 0.3.0 (commit 1d81bf5), before the architecture change.
# results: re-recorded once the pair-binning kernel lost fastmath, whose compiled code (and last
# bits) differed between a fresh compile and Numba's cache (docs/performance.md, "bit identity"),
# and again when R* and beta became count-weighted fits (an intended change of the estimator,
# docs/statistics.md), and when the results gained the CF bounds variables <dim>_bounds (the
# hash without them is unchanged: contact a84e9b37364d39cc10ae97c9, mean-field ff44a2cbb883d44bdd567071),
# and when the fits of beta and R* left LAPACK, whose kernels differ between machines (0.5.4,
# docs/performance.md, "Bit identity"; the same checksums under every OpenBLAS kernel type)
EXPECTED = {
    "contact/trajectory": "b1195f2f6c7df5d8f14b4319",
    "contact/results": "8caaab58232a6f59e700317b",
    "mean-field/trajectory": "752e0d272ac6c5f15871d99f",
    "mean-field/results": "5de5f72b7e154a28b50c48fa",
    "jacobi/trajectory": "d215f95461c911a0065205a9",
    "two-level/trajectory": "b95fb9c6dfab7e8ab557c950",
}


def data_checksum(ds: xr.Dataset) -> str:
    """sha256 of every variable's name, dtype, shape and bytes (attributes left out)."""
    digest = hashlib.sha256()
    for name in sorted(set(map(str, ds.variables)) - ADDED):
        values = np.ascontiguousarray(ds[name].values)
        if values.dtype.kind in "OUS":
            values = np.array([str(v) for v in values.ravel()])
        digest.update(f"{name}|{values.dtype.str}|{values.shape}|".encode())
        digest.update(values.tobytes())
    return digest.hexdigest()[:24]


@pytest.fixture(scope="module")
def checksums(tmp_path_factory):
    out = {}
    for model, spec in RUNS.items():
        path = run_simulation(spec, tmp_path_factory.mktemp(model) / "t.nc", progress=False)
        with open_trajectory(path) as ds:
            out[f"{model}/trajectory"] = data_checksum(ds.load())
            if model in ANALYZED:
                out[f"{model}/results"] = data_checksum(analyze(ds, OPTIONS))
    return out


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_unchanged_bit_for_bit(checksums, name):
    assert checksums[name] == EXPECTED[name], f"{name} changed: {checksums[name]}"
