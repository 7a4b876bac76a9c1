"""Cache keys follow the code each step kind runs: edits of a copied package tree.

Every module in any step function's closure is edited in a copy of the package (a real
statement: a number in the code changed), and the fingerprints of every kind are
recomputed from the copy: exactly the kinds whose closure holds the module change. The
module lists come from the package itself; the named expectations below (the simulator,
the Gauss–Seidel solve, the analysis kernels) are found by what the modules define, so
they survive modules being moved or split.
"""

import ast
import shutil
import sys
import time
from pathlib import Path

import pytest

from polyshear.paper import cache, codegraph, pipeline, steps

KINDS = {k.name: k.fn.__name__ for k in pipeline.KINDS.values() if k.fn.__module__ == steps.__name__}
STEPS = steps.__name__


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    root = tmp_path_factory.mktemp("tree")
    shutil.copytree(cache.ROOT / "polyshear", root / "polyshear", ignore=shutil.ignore_patterns("__pycache__"))
    return root


def fingerprints(root) -> dict:
    return {kind: cache.function_fingerprint(root, STEPS, fn) for kind, fn in KINDS.items()}


def closures(root) -> dict:
    tree = codegraph.Tree(Path(root))
    return {kind: codegraph.function_closure(tree, STEPS, fn)[1] for kind, fn in KINDS.items()}


def edit_statement(path: Path) -> str:
    """Change one number in the code of ``path`` (the last one; else add an assignment)."""
    text = path.read_text()
    numbers = [n for n in ast.walk(ast.parse(text)) if isinstance(n, ast.Constant) and type(n.value) in (int, float)
               and n.lineno == n.end_lineno]
    if not numbers:
        return text + "\n_edited = 1\n"
    node = max(numbers, key=lambda n: (n.lineno, n.col_offset))
    lines = text.splitlines(keepends=True)
    line = lines[node.lineno - 1]
    lines[node.lineno - 1] = line[:node.col_offset] + repr(node.value + 1) + line[node.end_col_offset:]
    return "".join(lines)


def edit_commentary(path: Path) -> str:
    """Add a comment and change (or add) the module docstring: no code changes."""
    tree = ast.parse(path.read_text())
    doc = ast.get_docstring(tree, clean=False)
    text = path.read_text()
    if doc is not None:
        first = tree.body[0]
        lines = text.splitlines(keepends=True)
        body = "".join(lines[: first.end_lineno])
        text = '"""Rewritten docstring."""\n' + text[len(body):]
    return "# a new comment\n" + text.replace("\n\n", "\n\n# another comment\n\n", 1)


def changed_kinds(root: Path, module: str, new_text: str, base: dict) -> set:
    path = codegraph.Tree(root).file(module)
    old = path.read_text()
    try:
        path.write_text(new_text)
        after = fingerprints(root)
    finally:
        path.write_text(old)
    return {k for k in base if after[k] != base[k]}


@pytest.fixture(scope="module")
def state(copy):
    base = fingerprints(copy)
    assert base == {kind: cache.code_fingerprint(pipeline.KINDS[kind].fn) for kind in KINDS}  # the copy is the package
    return base, closures(copy)


def test_editing_any_module_changes_exactly_the_kinds_that_run_it(copy, state):
    base, closure = state
    modules = sorted(set().union(*closure.values()))
    assert len(modules) >= 20
    wrong = {}
    for module in modules:
        path = codegraph.Tree(copy).file(module)
        got = changed_kinds(copy, module, edit_statement(path), base)
        expected = {k for k, mods in closure.items() if module in mods}
        if got != expected:
            wrong[module] = (sorted(got), sorted(expected))
    assert not wrong, wrong


def test_comments_and_docstrings_change_no_key(copy, state):
    base, closure = state
    for module in sorted(set().union(*closure.values())) + [STEPS]:
        path = codegraph.Tree(copy).file(module)
        assert changed_kinds(copy, module, edit_commentary(path), base) == set(), module


def defining(closure_modules, root, predicate) -> list:
    tree = codegraph.Tree(root)
    return [m for m in sorted(closure_modules)
            if any(isinstance(n, ast.FunctionDef) and predicate(n.name) for n in ast.walk(tree.parse(m)))]


def test_the_simulator_and_the_gauss_seidel_solve_re_run_simulations_only(copy, state):
    base, closure = state
    loop = defining(closure["simulate"], copy, lambda name: name == "run_simulation")
    gauss_seidel = defining(closure["simulate"], copy, lambda name: "gauss_seidel" in name.lower())
    assert loop and gauss_seidel  # the default preconditioner is in the simulation's key (it was not)
    analyses = {"accumulate", "results", "snapshot", "synthetic"}
    for module in loop:  # the run loop: the paired windows step the integrator without it
        got = changed_kinds(copy, module, edit_statement(codegraph.Tree(copy).file(module)), base)
        assert "simulate" in got and not got & analyses, module
    for module in gauss_seidel:  # the contact solve: simulations and paired windows
        got = changed_kinds(copy, module, edit_statement(codegraph.Tree(copy).file(module)), base)
        assert {"simulate", "paired"} <= got and not got & analyses, module


def test_analysis_kernels_re_run_analyses_only(copy, state):
    base, closure = state
    kernels = [m for m in sorted(closure["accumulate"]) if m.startswith("polyshear.analysis.")]
    assert kernels
    for module in kernels:
        got = changed_kinds(copy, module, edit_statement(codegraph.Tree(copy).file(module)), base)
        assert {"accumulate", "results"} <= got and not got & {"simulate", "synthetic"}, module


def test_a_step_function_edit_changes_its_own_kind_only(copy, state):
    base, _ = state
    path = codegraph.Tree(copy).file(STEPS)
    tree = ast.parse(path.read_text())
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == KINDS["snapshot"])
    lines = path.read_text().splitlines(keepends=True)
    indent = " " * fn.body[-1].col_offset
    lines.insert(fn.body[-1].end_lineno, f"{indent}_edited = 1\n")
    assert changed_kinds(copy, STEPS, "".join(lines), base) == {"snapshot"}


TINY = ["n=150", "strain=0.3", "strain_rate=1e-2", "transient=0.1", "r_max=8", "far_offset=2", "field_extent=5",
        "size_bins=6", "n_blocks=4", "jamming_n=64", "jamming_seeds=1", "disk_frames=2", "paired_dt=0.1,0.2",
        "paired_tolerance=1e-6,1e-4", "paired_windows=2"]


def run_traced(fn, *args) -> set:
    """The package modules whose Python code runs while ``fn(*args)`` runs (this thread)."""
    seen = set()
    importing = [0]  # module bodies running: what runs inside them is an import, not the step's work

    def profile(frame, event, arg):
        if frame.f_code.co_name == "<module>":
            importing[0] += {"call": 1, "return": -1}.get(event, 0)
        elif event == "call" and not importing[0]:
            name = frame.f_globals.get("__name__", "")
            if name == codegraph.PACKAGE or name.startswith(codegraph.PACKAGE + "."):
                seen.add(name + ":" + frame.f_code.co_name)

    previous = sys.getprofile()
    sys.setprofile(profile)
    try:
        fn(*args)
    finally:
        sys.setprofile(previous)
    return seen


def test_every_module_a_step_runs_is_in_its_fingerprint(tmp_path):
    # the keys leave the package version out (polyshear.paper.cache): this is what makes
    # that safe. One real step of every kind the paper's figures need, each traced on its own.
    import dask

    from polyshear.paper import catalog, make, presets
    from polyshear.paper.paths import Layout

    layout = Layout(tmp_path)
    settings = presets.resolve("quick", TINY)
    plans = make.plan(list(catalog.ALL), settings)
    every = pipeline.closure([s for named in plans.values() for s in named.values()])
    first = {}
    for step in every:  # in dependency order
        first.setdefault(step.kind, step)
    assert {"simulate", "accumulate", "results", "paired", "jamming", "dissipation", "simulate_above_jamming",
            "snapshot"} <= set(first)
    tree = codegraph.Tree(cache.ROOT)
    outside = {}
    for kind, step in first.items():
        fn = pipeline.KINDS[kind].fn
        allowed = codegraph.function_closure(tree, fn.__module__, fn.__name__)[1] | {fn.__module__}
        pipeline.run(list(step.inputs), layout, progress=False)
        out = tmp_path / "traced" / f"{kind}{step.data(layout).suffix}"
        out.parent.mkdir(exist_ok=True)
        start = time.perf_counter()
        with dask.config.set(scheduler="synchronous"):
            ran = run_traced(fn, step.params, [s.data(layout) for s in step.inputs], out)
        print(kind, round(time.perf_counter() - start, 1), "s traced")
        ran_outside = sorted(r for r in ran if r.split(":")[0] not in allowed)
        if ran_outside:
            outside[kind] = ran_outside
    assert not outside, outside


def test_the_tracer_sees_the_functions_a_call_runs_but_not_imports():
    from polyshear import box

    assert "polyshear.box:offset" in run_traced(box.offset, 0.3, 10.0)
    # what a module's body runs (an import's work) is not counted
    body = compile("from polyshear import box\nbox.offset(0.3, 10.0)\n", "imported.py", "exec")
    assert not run_traced(exec, body, {"__name__": "imported"})
