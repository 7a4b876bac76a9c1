"""Machine-readable file schemas (``data_schema/*.json``): the one place where a variable's
dims, ``units`` and ``long_name`` are written, the builder that takes them from there and
the validator that enforces them.

`build(name, data, coords, attrs)` makes a Dataset of schema ``name`` from plain arrays
(names in, labels from the schema; a rule with ``"coordinate": true`` becomes a coordinate
wherever it is passed); `upgrade(ds, name)` brings a file of an older version listed
under the schema's ``upgrades`` to the current layout; `variable_rules(name)` gives the rules to writers that
do not go through xarray (the NetCDF writer of `polyshear.trajectory`). xarray never
interprets attributes, so `validate(ds, "trajectory")` checks dimensions, variables (dims,
dtype kind, required attrs, CF ``bounds``) and global attributes, and raises `InputError`
naming the first problem. A rule's ``optional_attrs`` that name a variable (``"bounds":
"radius_bin_bounds"``) are written only when that variable is built, so files from before
it existed stay valid.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

from polyshear.errors import InputError

SCHEMA_DIR = Path(__file__).resolve().parent.parent / "data_schema"

_DTYPE_KINDS = {"float": "f", "int": "iu", "str": "UOS", "bool": "b"}
_ATTR_TYPES = {"float": (float, int, np.floating, np.integer), "int": (int, np.integer), "str": (str,)}


@functools.cache
def load(name: str) -> dict:
    """The schema ``data_schema/<name>.json`` as a dict."""
    path = SCHEMA_DIR / f"{name}.json"
    if not path.exists():
        raise InputError(f"no schema named {name!r} in {SCHEMA_DIR}")
    return json.loads(path.read_text())


def schema_tag(name: str) -> str:
    """The value of the ``schema`` global attribute, e.g. ``polyshear-trajectory/1``."""
    s = load(name)
    return f"{s['name']}/{s['version']}"


def variable_rules(name: str) -> dict:
    """Every variable of schema ``name`` (required, then optional) → its rule (dims, dtype, attrs)."""
    s = load(name)
    return {**s.get("variables", {}), **s.get("optional_variables", {})}


def coordinate_names(name: str) -> list[str]:
    """Variables of schema ``name`` that are coordinates (``"coordinate": true``), in schema order."""
    return [var for var, rule in variable_rules(name).items() if rule.get("coordinate")]


def label_table(name: str) -> str:
    """Every variable of schema ``name`` with its dims, ``units`` and ``long_name``, as a
    Markdown table (written into ``data_schema/README.md``, checked against it by the tests).

    Parameters
    ----------
    name : str
        ``"trajectory"`` or ``"results"``.

    Returns
    -------
    str
        The table, one row per variable (required, then optional), in schema order.
    """
    rows = ["| variable | dims | units | long_name (axis label) |", "|---|---|---|---|"]
    for var, rule in variable_rules(name).items():
        attrs = rule.get("attrs", {})
        units = attrs.get("units", "–" if "bounds" not in var else "(coordinate's)")
        rows.append(f"| `{var}` | {', '.join(rule['dims']) or '–'} | {units} | {attrs.get('long_name', '')} |")
    return "\n".join(rows)


def upgrade(ds, name: str = "trajectory"):
    """``ds`` in the current layout of schema ``name`` if it follows an older version that the
    schema lists under ``upgrades`` (the coordinates set, the attributes of this version);
    any other ``ds`` is returned unchanged, for `validate` to judge."""
    s = load(name)
    tag = ds.attrs.get("schema")
    old = {f"{s['name']}/{v}" for v in s.get("upgrades", {})}
    if tag not in old:
        return ds
    rules = variable_rules(name)
    ds = ds.set_coords([v for v in coordinate_names(name) if v in ds.data_vars])
    for var in ds.variables:
        if var in rules:
            ds.variables[var].attrs = {**ds.variables[var].attrs, **rules[var].get("attrs", {})}
    ds.attrs = {**ds.attrs, "schema": schema_tag(name), "upgraded_from": tag}
    return ds


def build(name: str, data: dict, coords: dict | None = None, attrs: dict | None = None,
          extra_attrs: dict | None = None):
    """A Dataset of schema ``name``: each ``data``/``coords`` entry (variable name → array)
    gets its dims and attributes from the schema, plus ``extra_attrs[var]`` if given.

    Raises `InputError` for a name the schema does not know (so a new variable is
    described in the schema first); `validate` checks the rest.
    """
    import xarray as xr

    rules = variable_rules(name)
    extra_attrs = extra_attrs or {}

    built = {*data, *(coords or {})}

    def labelled(values: dict) -> dict:
        out = {}
        for var, value in values.items():
            if var not in rules:
                raise InputError(f"variable {var!r} is not in schema {load(name)['name']!r} (data_schema/{name}.json)")
            # an optional attribute that names a variable (CF bounds) only when that variable is built
            optional = {k: v for k, v in rules[var].get("optional_attrs", {}).items() if v in built}
            out[var] = (tuple(rules[var]["dims"]), np.asarray(value), {**rules[var].get("attrs", {}), **optional,
                                                                      **extra_attrs.get(var, {})})
        return out

    coord_names = set(coordinate_names(name))
    coords = {**{k: v for k, v in data.items() if k in coord_names}, **(coords or {})}
    data = {k: v for k, v in data.items() if k not in coord_names}
    return xr.Dataset(labelled(data), coords=labelled(coords), attrs=dict(attrs or {}))


def validate(ds, name: str = "trajectory", source: str = "dataset") -> None:
    """Raise `InputError` unless ``ds`` follows schema ``name``."""
    s = load(name)
    where = f"{source} is not a valid {s['name']} file"
    tag = ds.attrs.get("schema")
    if tag != schema_tag(name):
        raise InputError(f"{where}: global attribute 'schema' is {tag!r}, expected {schema_tag(name)!r}")
    for dim, size in s.get("dimensions", {}).items():
        if dim not in ds.sizes:
            raise InputError(f"{where}: missing dimension {dim!r}")
        if size is not None and ds.sizes[dim] != size:
            raise InputError(f"{where}: dimension {dim!r} has size {ds.sizes[dim]}, expected {size}")
    required = s.get("variables", {})
    optional = s.get("optional_variables", {})
    for var, rule in [*required.items(), *((v, r) for v, r in optional.items() if v in ds.variables)]:
        if var not in ds.variables:
            raise InputError(f"{where}: missing variable {var!r}")
        _check_variable(ds[var], var, rule, where)
        _check_bounds(ds, var, where)
    for attr, kind in s.get("attributes", {}).items():
        if attr not in ds.attrs:
            raise InputError(f"{where}: missing global attribute {attr!r}")
        if not isinstance(ds.attrs[attr], _ATTR_TYPES[kind]):
            raise InputError(f"{where}: global attribute {attr!r} should be {kind}, got {ds.attrs[attr]!r}")


def _check_bounds(ds, var: str, where: str) -> None:
    """A CF ``bounds`` attribute names a variable of ``var``'s dims plus one of size 2 holding
    lower ≤ upper edges."""
    bounds = ds[var].attrs.get("bounds")
    if bounds is None:
        return
    if bounds not in ds.variables:
        raise InputError(f"{where}: {var!r} names bounds {bounds!r}, which is missing")
    b = ds[bounds]
    if list(b.dims[:-1]) != list(ds[var].dims) or b.shape[-1] != 2:
        raise InputError(f"{where}: bounds {bounds!r} has dims {b.dims}, expected {(*ds[var].dims, 'nv')} with nv = 2")
    edges = np.asarray(b.values, dtype=float)
    if np.any(edges[..., 0] > edges[..., 1]):
        raise InputError(f"{where}: bounds {bounds!r} has a lower edge above its upper edge")


def _check_variable(da, var: str, rule: dict, where: str) -> None:
    if rule.get("coordinate") and var not in da.coords:
        raise InputError(f"{where}: {var!r} should be a coordinate, not a data variable")
    if list(da.dims) != rule["dims"]:
        raise InputError(f"{where}: variable {var!r} has dims {da.dims}, expected {tuple(rule['dims'])}")
    if da.dtype.kind not in _DTYPE_KINDS[rule["dtype"]]:
        raise InputError(f"{where}: variable {var!r} has dtype {da.dtype}, expected {rule['dtype']}")
    if "values" in rule and [str(v) for v in da.values] != rule["values"]:
        raise InputError(f"{where}: variable {var!r} should hold {rule['values']}")
    for attr, value in rule.get("attrs", {}).items():
        if attr == "units" and da.attrs.get(attr) != value:
            raise InputError(f"{where}: variable {var!r} needs attribute units={value!r}")
        if attr not in da.attrs:
            raise InputError(f"{where}: variable {var!r} is missing attribute {attr!r}")
