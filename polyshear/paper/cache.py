"""Content-addressed cache of pipeline steps.

A step is identified by its kind, its parameters, the keys of the steps it reads and the
code it runs: ``key = sha256(canonical JSON of {kind, params, inputs, code, libraries})[:20]``,
``code`` = `code_fingerprint` of the kind's step function: a hash of the
syntax trees (docstrings removed; comments never reach the tree) of exactly the code that
function can run, read from the source by `polyshear.paper.codegraph.function_closure`:

- the function's own definition and the module-level definitions of its module that it
  names (helpers, constants), transitively; not the rest of that module, so the six step
  functions of `polyshear.paper.steps` share a file without sharing a fingerprint;
- every package module those statements import (module-level imports they name, and
  imports inside them), with that module's whole import closure (module-level and
  function-level imports, ``from polyshear import sub``, relative imports).

Nothing is listed by hand: a module that moves, splits or appears is fingerprinted by
whichever step functions reach it through the imports. An edit of a comment or
docstring keeps every entry; a changed line of the simulator re-runs the simulations
(and everything downstream), a changed analysis line only the analyses. A function
defined outside the package (a test's toy kind) has the fingerprint "".
``libraries`` are the versions of the libraries that compute (`LIBRARIES`): their bits can
change with them. The package's own version is not in the key: the fingerprint already
says what changed, so a release that only changes the analyses keeps its simulations.
It is in every record (`polyshear.paper.steps`), as the version that made the entry.
Canonical JSON: sorted keys, no spaces, NaN refused, so equal parameters give equal
bytes. A changed parameter changes the key of that step and of everything downstream,
and nothing else.

An entry is a data file plus a small JSON record (parameters, inputs, wall time) that is
written last: an entry without its record is unfinished and is recomputed (or, for a
simulation, resumed). Every file is written atomically (`polyshear.atomic`), so a reader
never sees half a file; an entry that is there but cannot be read (a truncated or
damaged file) is recomputed (`readable`).
"""

from __future__ import annotations

import ast
import copy
import functools
import hashlib
import json
from pathlib import Path

from polyshear.atomic import atomic_path, read_json, write_json, write_text  # noqa: F401  (the cache's writers)
from polyshear.paper import codegraph
from polyshear.version import installed

# the libraries whose arithmetic ends up in a step's bits (kernels, fits, reductions)
COMPUTING = ("numpy", "scipy", "numba", "xarray", "dask")
LIBRARIES = {name: installed(name) for name in COMPUTING}


def canonical_json(obj) -> str:
    """Deterministic JSON text of ``obj`` (sorted keys, compact, no NaN)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


ROOT = Path(__file__).resolve().parents[2]  # the folder holding polyshear/


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return tree


def source_fingerprint(paths, extra: str = "") -> str:
    """Hash of the Python files' syntax trees with docstrings removed (comments never reach
    the tree), plus ``extra`` text."""
    digest = hashlib.sha256(extra.encode() + b"\0")
    for path in sorted(Path(p) for p in paths):
        digest.update(path.name.encode() + b"\0" + _code_text(Path(path).read_text()).encode() + b"\0")
    return digest.hexdigest()[:16]


@functools.lru_cache(maxsize=1024)
def _code_text(source: str) -> str:
    """The syntax tree of ``source`` without docstrings, as text."""
    return ast.dump(_strip_docstrings(ast.parse(source)))


def function_fingerprint(root, module: str, name: str) -> str:
    """Fingerprint of what function ``name`` of ``module`` can run, in the tree at ``root``."""
    tree = codegraph.Tree(Path(root))
    statements, modules = codegraph.function_closure(tree, module, name)
    own = "\n".join(ast.dump(_strip_docstrings(copy.deepcopy(node))) for node in statements)
    files = [tree.file(m) for m in sorted(modules)]
    return source_fingerprint(files, extra=f"{module}:{own}")


@functools.lru_cache(maxsize=None)
def _cached_fingerprint(module: str, name: str) -> str:
    return function_fingerprint(ROOT, module, name)


@functools.lru_cache(maxsize=None)
def code_fingerprint(fn) -> str:
    """`function_fingerprint` of the step function ``fn``; "" when it is not the package's."""
    module = getattr(fn, "__module__", "") or ""
    if codegraph.Tree(ROOT).file(module) is None or not module.startswith(codegraph.PACKAGE + "."):
        return ""
    return _cached_fingerprint(module, fn.__name__)


def step_key(kind: str, params: dict, inputs: tuple[str, ...] = (), code: str = "") -> str:
    """Hex key of a step: its kind, parameters, input keys, the fingerprint ``code`` of its
    function (`code_fingerprint`) and the computing libraries' versions (`LIBRARIES`)."""
    text = canonical_json(dict(kind=kind, params=params, inputs=list(inputs), code=code, libraries=LIBRARIES))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def unreadable(data: Path, record: Path) -> str:
    """Why a finished entry cannot be used ("" if it can): its record must parse as JSON and
    its data file open (NetCDF: the file and its metadata; ``.npz``: every array, whose
    CRCs zip checks; JSON: the whole text). Opening costs milliseconds, not a read of a
    trajectory's frames, so a damaged chunk inside a NetCDF variable is not caught here."""
    try:
        read_json(record)
    except (OSError, ValueError) as exc:
        return f"{record.name}: {_why(exc)}"
    try:
        if data.suffix == ".nc":
            import netCDF4

            netCDF4.Dataset(data, "r").close()
        elif data.suffix == ".npz":
            import numpy as np

            with np.load(data, allow_pickle=False) as z:
                for name in z.files:
                    z[name]
        else:
            read_json(data)
    except Exception as exc:  # noqa: BLE001  (any failure to read means: recompute)
        return f"{data.name}: {_why(exc, data)}"
    return ""


def _why(exc: BaseException, path: Path | None = None) -> str:
    text = " ".join(str(exc).split())
    if path is not None:  # the caller names the file already
        text = text.replace(f"'{path}'", "").replace(str(path), "").strip(" :")
    return f"{type(exc).__name__}: {text[:120]}" if text else type(exc).__name__
