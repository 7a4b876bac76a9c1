"""Every public function has a numpydoc docstring with the sections its signature calls for.

"Public" is derived, not listed: the names in each polyshear module's ``__all__``
(functions, and the methods and constructor fields of classes), plus the ``ds.polyshear``
accessor's methods. A function that takes arguments needs a ``Parameters`` section, one
that returns a value (an annotation other than None, or a ``return <value>`` / ``yield``
in its body) a ``Returns`` (or ``Yields``) section.
"""

import ast
import doctest
import importlib
import inspect
import pkgutil
import re
import textwrap

import pytest

import polyshear
from polyshear.analysis.accessor import PolyshearAccessor


def section(doc: str, name: str) -> bool:
    return re.search(rf"^\s*{name}\n\s*-{{3,}}\s*$", doc or "", flags=re.M) is not None


def modules():
    yield polyshear
    for info in pkgutil.walk_packages(polyshear.__path__, "polyshear."):
        if ".paper" in info.name or info.name.endswith("__main__"):
            continue  # the paper (an application, no __all__; importing it sets the Agg backend) and entry points
        yield importlib.import_module(info.name)


def plain(obj):
    return getattr(obj, "py_func", obj)  # a Numba dispatcher documents its Python function


def arguments(func) -> list[str]:
    names = list(inspect.signature(func).parameters)
    return names[1:] if names and names[0] in ("self", "cls") else names


def returns_value(func) -> bool:
    ann = inspect.signature(func).return_annotation
    if ann is not inspect.Signature.empty:
        return ann not in (None, "None")
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    body = tree.body[0]

    def walk(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue
            if isinstance(child, (ast.Yield, ast.YieldFrom)):
                return True
            if isinstance(child, ast.Return) and child.value is not None and not (
                    isinstance(child.value, ast.Constant) and child.value.value is None):
                return True
            if walk(child):
                return True
        return False

    return walk(body)


def public_callables():
    """(qualified name, function, is the constructor of a class) for every public callable."""
    seen = set()
    for module in modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.isclass(obj):
                if obj in seen or issubclass(obj, BaseException):
                    continue
                seen.add(obj)
                yield f"{obj.__module__}.{obj.__qualname__}", obj, True
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, (staticmethod, classmethod)):
                        member = member.__func__
                    if inspect.isfunction(member):
                        yield f"{obj.__module__}.{obj.__qualname__}.{attr}", member, False
            elif callable(obj) and inspect.isfunction(plain(obj)):
                func = plain(obj)
                if func in seen:
                    continue
                seen.add(func)
                yield f"{func.__module__}.{func.__qualname__}", func, False
    for attr, member in vars(PolyshearAccessor).items():
        if not attr.startswith("_") and inspect.isfunction(member):
            yield f"ds.polyshear.{attr}", member, False


def missing_sections():
    for name, func, constructor in public_callables():
        doc = inspect.getdoc(func) or ""
        if constructor:
            fields = [p for p in inspect.signature(func).parameters]
            if fields and not section(doc, "Parameters"):
                yield f"{name}: no Parameters section for its fields {', '.join(fields)}"
            continue
        if arguments(func) and not section(doc, "Parameters"):
            yield f"{name}: no Parameters section"
        if returns_value(func) and not (section(doc, "Returns") or section(doc, "Yields")):
            yield f"{name}: no Returns section"


def test_the_public_api_is_found():
    names = {name for name, _, _ in public_callables()}
    assert {"polyshear.spec.SimulationSpec", "polyshear.analysis.run.analyze", "polyshear.plots.plot_msd",
            "ds.polyshear.plot_flow", "polyshear.stats.block_jackknife"} <= names
    assert len(names) > 40


def test_every_public_function_documents_its_parameters_and_returns():
    missing = list(missing_sections())
    assert not missing, f"{len(missing)} public functions lack docstring sections:\n" + "\n".join(missing)


@pytest.mark.parametrize("doc, expected", [
    ("Parameters\n----------\nx : int\n", True),
    ("Parameters\n", False),
    ("The parameters are listed below.", False),
])
def test_sections_are_recognised_only_as_numpydoc_headings(doc, expected):
    assert section(doc, "Parameters") is expected


def test_returns_are_detected_from_the_body():
    def gives(x):
        if x:
            return x
        return None

    def nothing(x):
        def inner():
            return 1
        return

    assert returns_value(gives) and not returns_value(nothing)


def test_the_spec_docstring_example_runs():
    import polyshear.spec

    assert doctest.testmod(polyshear.spec).failed == 0
