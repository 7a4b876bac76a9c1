"""Mutated trajectory files are refused in one line or give the unmutated file's results.

A valid tiny trajectory is written once; each example applies one mutation (drop a
variable, change a dtype, shuffle frames, inject NaN/inf/huge values, perturb or delete
a global attribute), writes the file, and runs `open_trajectory` then `analyze`. Either
a `ValueError` (`InputError` is one) with a one-line message, or results identical to
the clean file's: never a crash, never a silent difference.

Not covered, because the file cannot reveal it: an ``alpha`` that the radii allow
(>= their span R_max/R_min; the analytic δ and the fraction above R* then follow the
declared α), and moving a disk by less than half the box within one frame.
"""

import os

import numpy as np
import pytest
import xarray as xr
from hypothesis import example, given, note, settings
from hypothesis import strategies as st

from polyshear.analysis import AnalysisOptions, FieldGrid, analyze
from polyshear.synthetic import synthetic_trajectory
from polyshear.trajectory import open_trajectory

OPTIONS = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=4, n_theta=8, xy_extent=4.0, n_xy=4), far_offset=1.0,
                          far_max=8.0, reference_ranges=((1.5, 6.0),), radius_bins=3, n_blocks=2)
EXAMPLES = 12 if os.environ.get("HYPOTHESIS_PROFILE", "ci") == "ci" else 500
CLEAN = synthetic_trajectory(n=150, n_frames=5, a2=-0.01, n_sources=3, noise=0.01, first_strain=0.4, seed=2)
ATTRS = sorted(CLEAN.attrs)
SPAN = float(CLEAN.radius.max() / CLEAN.radius.min())
VALUES = [np.nan, np.inf, -np.inf, 1e300, -1e300, 1e12, -1.0, 0.0]


def results_of(ds):
    res = analyze(ds, OPTIONS)
    return res.drop_attrs() if hasattr(res, "drop_attrs") else res.assign_attrs({})


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    path = tmp_path_factory.mktemp("clean") / "t.nc"
    CLEAN.to_netcdf(path)
    with open_trajectory(path) as ds:
        return results_of(ds)


@st.composite
def dropped_variable(draw):
    name = draw(st.sampled_from(sorted(CLEAN.variables)))
    return f"drop {name}", lambda ds: ds.drop_vars(name)


@st.composite
def changed_dtype(draw):
    name = draw(st.sampled_from(sorted(CLEAN.data_vars)))
    dtype = draw(st.sampled_from(["float32", "float64", "int32", "int64", "int8"]))
    return f"{name} as {dtype}", lambda ds: ds.assign({name: ds[name].astype(dtype)})


@st.composite
def shuffled_frames(draw):
    order = draw(st.permutations(range(CLEAN.sizes["frame"])))

    def shuffle(ds):
        out = ds.isel(frame=list(order))
        return out.assign_coords(frame=("frame", ds.frame.values, ds.frame.attrs))

    return f"frames in order {order}", shuffle


@st.composite
def injected_value(draw):
    name = draw(st.sampled_from(["position", "image", "radius", "strain", "le_offset", "step", "time",
                                 "potential_energy"]))
    shape = CLEAN[name].shape
    index = tuple(draw(st.integers(0, n - 1)) for n in shape)
    value = draw(st.sampled_from(VALUES))

    def inject(ds):
        ds = ds.copy(deep=True)
        data = ds[name].values
        if data.dtype.kind in "iu":
            if not np.isfinite(value) or abs(value) > 2**62:
                value_ = np.iinfo(data.dtype).max
            else:
                value_ = int(value)
            data[index] = value_
        else:
            data[index] = value
        return ds

    return f"{name}{list(index)} = {value}", inject


@st.composite
def perturbed_attribute(draw):
    name = draw(st.sampled_from(ATTRS))
    kind = draw(st.sampled_from(["scale", "value", "delete", "text"]))
    old = CLEAN.attrs[name]
    if kind == "scale" and isinstance(old, (int, float, np.number)) and not isinstance(old, bool):
        new = old * draw(st.sampled_from([2, 0.5, -1, 1.001]))
        new = type(old)(new) if isinstance(old, (int, np.integer)) else new
    elif kind == "value":
        new = draw(st.sampled_from(VALUES))
    elif kind == "text":
        new = draw(st.sampled_from(["", "bidisperse", "contact", "x"]))
    else:
        new = None
    if name == "alpha" and isinstance(new, (int, float)) and np.isfinite(new) and new >= SPAN:
        new = SPAN / 2  # an alpha the radii allow is not detectable (module docstring); one below their span is

    def perturb(ds):
        ds = ds.copy()
        ds.attrs = dict(ds.attrs)
        if new is None:
            del ds.attrs[name]
        else:
            ds.attrs[name] = new
        return ds

    return f"attribute {name} = {new!r}", perturb


mutations = st.one_of(dropped_variable(), changed_dtype(), shuffled_frames(), injected_value(), perturbed_attribute())


def _pinned(label, change):
    def mutate(ds):
        ds = ds.copy(deep=True)
        change(ds)
        return ds
    return label, mutate


# the fault campaign's silent wrong answers (issue 17), pinned so every profile runs them
@settings(max_examples=EXAMPLES, deadline=None)
@given(mutation=mutations)
@example(mutation=_pinned("le_offset = 0", lambda ds: ds.le_offset.values.fill(0.0)))
@example(mutation=_pinned("image x set to 5 at frame 2", lambda ds: ds.image.values.__setitem__((2, slice(None), 0), 5)))
@example(mutation=_pinned("box_length doubled", lambda ds: ds.attrs.update(box_length=2 * ds.attrs["box_length"])))
@example(mutation=_pinned("one NaN position", lambda ds: ds.position.values.__setitem__((3, 7, 0), np.nan)))
def test_a_mutated_file_is_refused_in_one_line_or_gives_the_same_results(reference, tmp_path_factory, mutation):
    label, mutate = mutation
    note(label)
    path = tmp_path_factory.mktemp("m") / "t.nc"
    try:
        mutate(CLEAN).to_netcdf(path)
    except (ValueError, TypeError, OverflowError):  # xarray cannot even write it: nothing to open
        return
    try:
        with open_trajectory(path) as ds:
            res = results_of(ds)
    except ValueError as exc:  # InputError is a ValueError
        assert "\n" not in str(exc).strip(), (label, str(exc))
        return
    xr.testing.assert_identical(res, reference)
