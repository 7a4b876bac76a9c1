"""Cache keys, canonical JSON and atomic writes of the paper pipeline."""

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from polyshear.paper import cache

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=10,
)


@given(st.dictionaries(st.text(max_size=6), json_values, max_size=6))
def test_key_ignores_key_order_and_round_trips(params):
    reordered = dict(reversed(list(params.items())))
    assert cache.step_key("k", params) == cache.step_key("k", reordered)
    assert json.loads(cache.canonical_json(params)) == params


@given(st.dictionaries(st.text(min_size=1, max_size=6), st.integers(), min_size=1, max_size=5), st.integers())
def test_changed_value_changes_key(params, delta):
    name = sorted(params)[0]
    changed = dict(params, **{name: params[name] + (delta or 1)})
    assert cache.step_key("k", params) != cache.step_key("k", changed)


def test_key_depends_on_kind_inputs_and_the_computing_libraries(monkeypatch):
    base = cache.step_key("a", {"x": 1}, ("k1",))
    assert base != cache.step_key("b", {"x": 1}, ("k1",))
    assert base != cache.step_key("a", {"x": 1}, ("k2",))
    assert set(cache.LIBRARIES) == set(cache.COMPUTING) and cache.LIBRARIES["numba"]
    for name in cache.COMPUTING:
        monkeypatch.setitem(cache.LIBRARIES, name, cache.LIBRARIES[name] + ".post1")
        assert base != cache.step_key("a", {"x": 1}, ("k1",)), name
        monkeypatch.undo()


def test_the_package_version_is_not_in_the_key(monkeypatch):
    # what a release changed is in the code fingerprints (tests/test_cache_keys.py), so a
    # release that changes only the analyses keeps its simulations
    hashed = []
    canonical = cache.canonical_json
    monkeypatch.setattr(cache, "canonical_json", lambda obj: hashed.append(obj) or canonical(obj))
    cache.step_key("a", {"x": 1}, ("k1",), code="c")
    assert set(hashed[0]) == {"kind", "params", "inputs", "code", "libraries"}
    assert hashed[0]["libraries"] == cache.LIBRARIES


def test_nan_is_refused():
    with pytest.raises(ValueError):
        cache.canonical_json({"x": float("nan")})


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "sub" / "out.png"
    target.parent.mkdir()
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with cache.atomic_path(target) as tmp:
            assert tmp.suffix == ".png" and tmp.parent == target.parent
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.png"]


def test_write_json_replaces_whole_file(tmp_path):
    path = tmp_path / "a.json"
    cache.write_json(path, {"a": 1})
    cache.write_json(path, {"b": [1, 2]})
    assert cache.read_json(path) == {"b": [1, 2]}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_code_fingerprint_follows_code_not_comments_or_docstrings(tmp_path):
    path = tmp_path / "m.py"
    path.write_text('"""Module doc."""\n\ndef f(x):\n    """Doc."""\n    return x + 1  # one\n')
    base = cache.source_fingerprint([path])
    path.write_text('"""Other doc."""\n\n\ndef f(x):\n    """Changed doc."""\n    # a new comment\n    return x + 1\n')
    assert cache.source_fingerprint([path]) == base
    path.write_text('"""Module doc."""\n\ndef f(x):\n    """Doc."""\n    return x + 2\n')
    assert cache.source_fingerprint([path]) != base


def test_every_step_kind_has_code_and_the_simulator_is_not_analysis():
    from polyshear.paper import codegraph, pipeline, steps

    kinds = [k for k in pipeline.KINDS.values() if k.fn.__module__ == steps.__name__]
    assert len(kinds) >= 6
    prints = {k.name: cache.code_fingerprint(k.fn) for k in kinds}
    assert all(prints.values()) and len(set(prints.values())) == len(prints)
    tree = codegraph.Tree(cache.ROOT)
    closure = {k.name: codegraph.function_closure(tree, steps.__name__, k.fn.__name__)[1] for k in kinds}
    assert not any(m.startswith("polyshear.analysis") for m in closure["simulate"])
    assert "polyshear.simulate" in closure["simulate"] and "polyshear.simulate" not in closure["accumulate"]
    # drawing code is in no step's closure
    assert not any(m.startswith(("polyshear.paper.figures", "polyshear.paper.style")) for c in closure.values() for m in c)


def test_accumulation_runs_no_fit_so_its_key_may_leave_the_fits_out(monkeypatch):
    # whether "accumulate" fingerprints analysis/fits follows its imports; whatever they are,
    # the pass over the frames calls nothing in the fits
    from polyshear.analysis import AnalysisOptions, FieldGrid, accumulate, fits
    from polyshear.synthetic import synthetic_trajectory

    traj = synthetic_trajectory(n=200, n_frames=5, a2=-0.01, n_sources=3, noise=0.01, seed=1)
    options = AnalysisOptions(grid=FieldGrid(r_max=8.0, n_r=8, n_theta=12, xy_extent=5.0, n_xy=5),
                              reference_ranges=((2.0, 2.8),), radius_bins=5, far_offset=2.0, far_max=8.0, n_blocks=2)

    def refuse(*args, **kwargs):
        raise AssertionError("accumulate called into analysis/fits")

    for name in dir(fits):
        if callable(getattr(fits, name)) and getattr(getattr(fits, name), "__module__", "") == fits.__name__:
            monkeypatch.setattr(fits, name, refuse)
    assert accumulate(traj, options)["block_windows"].sum() > 0
