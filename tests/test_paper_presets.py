"""Presets and ``--set`` overrides."""

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear.errors import InputError
from polyshear.paper import presets


def test_paper_preset_is_the_papers_parameters():
    s = presets.resolve("paper")
    spec = s.spec("alpha10")
    assert (spec.n, spec.phi, spec.strain_rate, spec.strain, spec.dissipation) == (2500, 0.93, 1e-4, 10.0, "contact")
    assert s.spec("bidisperse").n == 3098
    assert set(presets.SYSTEMS) == {"alpha2", "alpha3", "alpha4", "alpha5", "alpha10", "bidisperse"}


SMALL_FIELD = ["r_max=2", "far_offset=1", "field_extent=1", "trade_n=100"]


@given(st.integers(100, 100_000))
def test_n_scales_bidisperse_unless_set(n):
    s = presets.resolve("quick", [f"n={n}", *SMALL_FIELD])
    assert s.n == n and s.n_bidisperse == round(n * 3098 / 2500)
    s = presets.resolve("quick", [f"n={n}", "n_bidisperse=177", *SMALL_FIELD])
    assert s.n_bidisperse == 177


@pytest.mark.parametrize("items", [["n=300"], ["r_max=30"], ["field_extent=15"], ["trade_n=200,800"]])
def test_fields_must_fit_in_half_the_box(items):
    with pytest.raises(InputError, match="exceeds half the box"):
        presets.resolve("quick", items)


def test_values_take_the_type_of_the_default():
    s = presets.resolve("quick", ["strain=2", "seed=3", "dissipation=mean-field", "trade_dt=0.05, 0.1"])
    assert s.strain == 2.0 and isinstance(s.strain, float)
    assert s.seed == 3 and isinstance(s.seed, int)
    assert s.dissipation == "mean-field" and s.trade_dt == (0.05, 0.1)
    assert presets.resolve("quick") == presets.PRESETS["quick"]


@pytest.mark.parametrize("item", [
    "nope=1", "n", "n=1.5", "n=abc", "n=1", "phi=1.2", "dt=nan", "dt=-0.1", "dissipation=magic",
    "trade_n=", "trade_dt=0.1,x", "window=0.0031", "r_max=2", "angular_bins=2", "strain=0.1",
])
def test_bad_overrides_are_input_errors(item):
    with pytest.raises(InputError):
        presets.resolve("quick", [item])


def test_unknown_preset():
    with pytest.raises(InputError, match="unknown preset"):
        presets.resolve("fast")


def test_every_key_is_overridable():
    s = presets.PRESETS["quick"]
    for f in dataclasses.fields(presets.Settings):
        if f.name == "preset":
            continue
        value = getattr(s, f.name)
        if value == ():  # empty: derived (the analysis knobs' values follow r_max and far_offset)
            value = {"trade_r_max": s.r_max_values(), "trade_far_offset": s.far_offset_values()}[f.name]
        text = ",".join(map(str, value)) if isinstance(value, tuple) else str(value)
        assert getattr(presets.resolve("quick", [f"{f.name}={text}"]), f.name) == value


@pytest.mark.parametrize("box", [90.0, 100.0, 150.0])
def test_box_length_gives_every_system_that_box(box):
    """The paper's "L/⟨R⟩ = 100 constant": N follows per system, the expected box is L."""
    s = presets.resolve("paper", [f"box_length={box:g}"])
    ns = set()
    for name in presets.SYSTEMS:
        spec = s.spec(name)
        ns.add(spec.n)
        assert abs(presets.expected_box(spec) / box - 1) < 1.0 / spec.n  # one disk's rounding at most
    assert len(ns) == len(presets.SYSTEMS)  # N differs between the distributions
    assert s.spec("alpha10", n=5000).n == 5000  # an explicit n (the trade study's) still wins


def test_box_length_negative_refused():
    with pytest.raises(InputError, match="box_length"):
        presets.resolve("paper", ["box_length=-1"])
