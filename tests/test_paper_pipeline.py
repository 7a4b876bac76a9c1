"""The step graph: cache hits, recomputing only dependents, interruptions (inline runs)."""

import json

import pytest

from polyshear.paper import cache, pipeline
from polyshear.paper.paths import Layout

CALLS = []


@pipeline.register("toy_source", "json")
def _source(params, inputs, out):
    CALLS.append(("toy_source", params["value"]))
    cache.write_json(out, {"value": params["value"]})


@pipeline.register("toy_scale", "json")
def _scale(params, inputs, out):
    CALLS.append(("toy_scale", params["factor"]))
    if params.get("fail"):
        out.write_text("half")  # a crash after a partial, non-atomic write
        raise KeyboardInterrupt
    total = sum(cache.read_json(p)["value"] for p in inputs) * params["factor"]
    cache.write_json(out, {"value": total})
    return {"note": "scaled"}


def graph(value=1, factor=2, other=5, fail=False):
    a = pipeline.Step.make("toy_source", {"value": value})
    b = pipeline.Step.make("toy_source", {"value": other})
    c = pipeline.Step.make("toy_scale", {"factor": factor, "fail": fail}, [a, b])
    d = pipeline.Step.make("toy_scale", {"factor": 10, "fail": False}, [b])
    return a, b, c, d


def test_second_run_recomputes_nothing(tmp_path):
    layout = Layout(tmp_path)
    CALLS.clear()
    a, b, c, d = graph()
    first = pipeline.run([c, d], layout, progress=False)
    assert first.count("computed") == 4 and first.count("hits") == 0
    assert cache.read_json(c.data(layout)) == {"value": 12}
    assert first.records[c.key]["note"] == "scaled" and first.records[c.key]["wall_seconds"] >= 0
    CALLS.clear()
    second = pipeline.run([c, d], layout, progress=False)
    assert CALLS == [] and second.count("hits") == 4 and second.count("computed") == 0


def test_changed_parameter_recomputes_only_dependents(tmp_path):
    layout = Layout(tmp_path)
    pipeline.run(list(graph()[2:]), layout, progress=False)
    CALLS.clear()
    _, _, c, d = graph(value=3)
    report = pipeline.run([c, d], layout, progress=False)
    assert sorted(CALLS) == [("toy_scale", 2), ("toy_source", 3)]  # b and d untouched
    assert {s.key for s in report.hits} == {graph()[1].key, d.key}
    assert cache.read_json(c.data(layout)) == {"value": 16}


def test_interrupted_step_leaves_no_entry_and_is_redone(tmp_path):
    layout = Layout(tmp_path)
    a, b, c, d = graph(fail=True)
    with pytest.raises(KeyboardInterrupt):
        pipeline.run([a, b, c], layout, progress=False)
    assert a.done(layout) and b.done(layout) and not c.done(layout)
    assert not c.record(layout).exists()
    CALLS.clear()
    c_ok = pipeline.Step.make("toy_scale", {"factor": 2, "fail": False}, [a, b])
    pipeline.run([c_ok], layout, progress=False)
    assert CALLS == [("toy_scale", 2)]
    record = json.loads(c_ok.record(layout).read_text())
    assert record["inputs"] == [a.key, b.key] and record["params"]["factor"] == 2


def test_closure_orders_inputs_first_without_repeats():
    a, b, c, d = graph()
    order = pipeline.closure([d, c, c])
    keys = [s.key for s in order]
    assert len(keys) == len(set(keys)) == 4
    for step in order:
        assert all(keys.index(i.key) < keys.index(step.key) for i in step.inputs)


def test_the_longest_simulations_are_expected_to_cost_most():
    from polyshear.paper import presets, steps

    settings = presets.resolve("paper", [])
    alpha10 = steps.simulation(settings, "alpha10")
    costs = {name: pipeline._expected_cost(s) for name, s in {
        "alpha10": alpha10,
        "bidisperse": steps.simulation(settings, "bidisperse"),
        "n=5000": steps.simulation(settings, "alpha10", n=5000),
        "strain=2.5": steps.simulation(settings, "alpha10", strain=2.5),
        "mean-field": steps.simulation(settings, "alpha10", dissipation="mean-field"),
    }.items()}
    assert costs["n=5000"] > costs["bidisperse"] > costs["alpha10"] > costs["strain=2.5"] > costs["mean-field"]


def test_simulations_are_submitted_first_and_longest_first_with_inputs_before_readers():
    from polyshear.paper import presets, steps

    settings = presets.resolve("paper", [])
    targets = [steps.results(settings, system) for system in ("alpha2", "alpha10", "bidisperse")]
    targets.append(steps.simulation(settings, "alpha10", strain=2.5))
    order = pipeline.submission_order(pipeline.closure(targets))
    kinds = [s.kind for s in order]
    n_sims = kinds.count("simulate")
    assert n_sims == 4 and set(kinds[:n_sims]) == {"simulate"}
    costs = [pipeline._expected_cost(s) for s in order[:n_sims]]
    assert costs == sorted(costs, reverse=True) and order[0].params["n"] == 3098
    keys = [s.key for s in order]
    assert all(keys.index(i.key) < keys.index(s.key) for s in order for i in s.inputs)
