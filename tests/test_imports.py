"""The package's imports: no cycle (module-level or inside functions), light submodules."""

import subprocess
import sys
import textwrap
from pathlib import Path

import polyshear
from polyshear.paper import codegraph

ROOT = Path(polyshear.__file__).resolve().parents[1]


def test_the_package_has_no_import_cycle():
    found = codegraph.cycles(codegraph.graph(codegraph.Tree(ROOT)))
    assert not found, "import cycles:\n" + "\n".join(" -> ".join(c) for c in found)


def write_tree(root: Path, files: dict) -> codegraph.Tree:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return codegraph.Tree(root)


def test_cycles_through_deferred_relative_and_submodule_imports_are_found(tmp_path):
    tree = write_tree(tmp_path, {
        "polyshear/__init__.py": "",
        "polyshear/a.py": "from polyshear import b\n",
        "polyshear/b.py": "def f():\n    from .sub import c\n",
        "polyshear/sub/__init__.py": "",
        "polyshear/sub/c.py": "import importlib\nimportlib.import_module('polyshear.a')\n",
        "polyshear/d.py": "from polyshear import e  # e is a name of the package, not a module\n",
        "polyshear/e.py": "import polyshear.d\n",
    })
    edges = codegraph.graph(tree)
    assert edges["polyshear.a"] == {"polyshear.b"} and edges["polyshear.b"] == {"polyshear.sub.c"}
    assert codegraph.cycles(edges) == [["polyshear.a", "polyshear.b", "polyshear.sub.c", "polyshear.a"],
                                       ["polyshear.d", "polyshear.e", "polyshear.d"]]


def test_function_closure_follows_only_what_the_function_names(tmp_path):
    tree = write_tree(tmp_path, {
        "polyshear/__init__.py": "",
        "polyshear/sim.py": "from polyshear import solver\n",
        "polyshear/solver.py": "def solve():\n    from polyshear.deep import x\n",
        "polyshear/deep.py": "x = 1\n",
        "polyshear/draw.py": "",
        "polyshear/steps.py": """\
            from polyshear import draw, sim
            from polyshear.sim import solver as s
            LIMIT = 3

            def register(f):
                return f

            def helper():
                return LIMIT

            @register
            def run_sim():
                return sim, helper()

            def run_draw():
                from polyshear import draw
                return draw
        """,
    })
    statements, modules = codegraph.function_closure(tree, "polyshear.steps", "run_sim")
    assert [getattr(n, "name", "LIMIT") for n in statements] == ["LIMIT", "helper", "run_sim"]
    assert modules == {"polyshear.sim", "polyshear.solver", "polyshear.deep"}
    assert codegraph.function_closure(tree, "polyshear.steps", "run_draw")[1] == {"polyshear.draw"}


def test_importing_the_geometry_loads_no_xarray_or_netcdf():
    code = ("import sys, polyshear.box, polyshear.sizes, polyshear.spec; "
            "print(sorted(m for m in ('xarray', 'netCDF4', 'dask', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_the_package_root_still_offers_its_names_and_the_accessor():
    code = ("import polyshear, xarray; f = polyshear.open_trajectory; "
            "print(polyshear.InputError.__name__, polyshear.SimulationSpec.__name__, f.__name__, "
            "hasattr(xarray.Dataset, 'polyshear'), polyshear.__version__ != '')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["InputError", "SimulationSpec", "open_trajectory", "True", "True"], out.stderr
