"""The trajectory schema (data_schema/trajectory.json), its validator and its README."""

import re

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, strategies as st

from polyshear import schema, trajectory
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec

SPEC = SimulationSpec(alpha=2.0, n=4, strain_rate=1e-2, strain=0.5, record_every=0.01, transient=0.1, dt=0.1)
S = schema.load("trajectory")


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    path = tmp_path_factory.mktemp("schema") / "t.nc"
    columns = dict(step=np.array([10, 20]), position=np.full((2, 4, 2), 0.5), image=np.zeros((2, 4, 2), dtype=np.int64),
                   potential_energy=np.ones(2), shear_stress=np.ones(2), **{k: np.ones(2) for k in trajectory.POWER_KEYS})
    log = dict(step=np.arange(3), potential_energy=np.ones(3), shear_stress=np.ones(3),
               **{k: np.ones(3) for k in trajectory.POWER_KEYS})
    trajectory.write_trajectory(path, SPEC, 5.0, np.ones(4), [columns], 2, log=log)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_a_written_file_validates(valid):
    schema.validate(valid, "trajectory")


@given(st.sampled_from(sorted(S["variables"])))
def test_every_required_variable_is_required(valid, name):
    with pytest.raises(InputError, match=f"missing (variable|dimension) '{name}'"):
        schema.validate(valid.drop_vars(name), "trajectory")


@given(st.sampled_from(sorted(S["attributes"])))
def test_every_global_attribute_is_required(valid, name):
    ds = valid.copy()
    del ds.attrs[name]
    with pytest.raises(InputError, match=f"'{name}'"):
        schema.validate(ds, "trajectory")


@given(st.sampled_from(sorted(n for n, k in S["attributes"].items() if k != "str")))
def test_numeric_attributes_must_be_numbers(valid, name):
    ds = valid.copy()
    ds.attrs[name] = "ten"
    with pytest.raises(InputError, match=f"global attribute '{name}' should be"):
        schema.validate(ds, "trajectory")


@given(st.sampled_from(sorted(n for n, r in {**S["variables"], **S["optional_variables"]}.items() if "units" in r["attrs"])))
def test_units_are_checked(valid, name):
    ds = valid.copy()
    ds[name] = ds[name].copy()
    ds[name].attrs["units"] = "m"
    with pytest.raises(InputError, match=f"'{name}' needs attribute units"):
        schema.validate(ds, "trajectory")


def test_dims_dtypes_values_and_tag_are_checked(valid):
    cases = [
        (lambda ds: ds.assign(radius=("frame", np.ones(2))), "'radius' has dims"),
        (lambda ds: ds.assign(image=ds.image.astype(float)), "'image' has dtype"),
        (lambda ds: ds.assign(log_strain=("frame", np.ones(2), ds.log_strain.attrs)), "'log_strain' has dims"),
        (lambda ds: ds.assign_coords(spatial=["y", "x"]), "'spatial' should hold"),
        (lambda ds: ds.assign_attrs(schema="polyshear-trajectory/0"), "global attribute 'schema'"),
    ]
    for change, message in cases:
        with pytest.raises(InputError, match=message):
            schema.validate(change(valid.copy()), "trajectory")


def test_the_schema_is_self_consistent():
    known = {"float", "int", "str", "bool"}
    dims = set(S["dimensions"]) | {"log"}
    for name, rule in {**S["variables"], **S["optional_variables"]}.items():
        assert set(rule["dims"]) <= dims and rule["dtype"] in known, name
        assert "long_name" in rule["attrs"], name
    assert set(S["attributes"].values()) <= known
    # every parameter of a run is a required attribute, with the right kind
    kinds = {float: "float", int: "int", str: "str"}
    for field, value in SimulationSpec().to_attrs().items():
        assert S["attributes"][field] == kinds[type(value)], field


def test_the_readme_explains_every_variable_and_attribute():
    text = (schema.SCHEMA_DIR / "README.md").read_text()
    documented = set(re.findall(r"`([a-z_A-Z]+)`", text))
    names = {*S["dimensions"], *S["variables"], *S["optional_variables"], *S["attributes"],
             *trajectory.derived_attrs(SPEC)}
    assert names - documented == set()


@pytest.mark.parametrize("name", ["trajectory", "results"])
def test_build_takes_dims_and_attributes_from_the_schema(name):
    rules = schema.variable_rules(name)
    sizes = dict.fromkeys(schema.load(name)["dimensions"], 2)
    sizes["spatial"] = 2
    picked = [v for v in rules if rules[v]["dims"] and rules[v]["dtype"] == "float"][:3]
    ds = schema.build(name, {v: np.zeros([sizes[d] for d in rules[v]["dims"]]) for v in picked},
                      attrs={"a": 1}, extra_attrs={picked[0]: {"comment": "extra"}})
    for v in picked:
        assert list(ds[v].dims) == rules[v]["dims"]
        assert {k: ds[v].attrs[k] for k in rules[v]["attrs"]} == rules[v]["attrs"]
    assert ds[picked[0]].attrs["comment"] == "extra" and ds.attrs == {"a": 1}


def test_build_refuses_a_variable_the_schema_does_not_describe():
    with pytest.raises(InputError, match="not in schema"):
        schema.build("results", {"msd_typo": np.zeros(2)})


def test_results_and_synthetic_datasets_do_not_retype_the_schema():
    """Their long names and units come from data_schema/ only (a retyped one would drift)."""
    from pathlib import Path

    root = Path(schema.__file__).parent
    for path in ("results.py", "synthetic.py", "analysis/pipeline.py"):
        text = (root / path).read_text()
        assert not re.search(r"[\"']long_name[\"']|long_name=|[\"']units[\"']", text), path
