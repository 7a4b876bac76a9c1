"""Content-addressed cache of pipeline steps, and atomic file writes.

A step is identified by its kind, its parameters, the keys of the steps it reads and the
code it runs: ``key = sha256(canonical JSON of {kind, params, inputs, polyshear version,
code})[:20]``, ``code`` the fingerprint of the package modules that kind runs (`CODE`):
a hash of their syntax trees without docstrings, so an edit of a comment or docstring
keeps every entry while a changed line of the simulator re-runs the simulations (and
everything downstream), a changed analysis line only the analyses.
Canonical JSON: sorted keys, no spaces, NaN refused, so equal parameters give equal
bytes. A changed parameter changes the key of that step and of everything downstream,
and nothing else.

An entry is a data file plus a small JSON record (parameters, inputs, wall time) that is
written last: an entry without its record is unfinished and is recomputed (or, for a
simulation, resumed). Every file is written to a temporary name in the same folder and
moved into place with ``os.replace``, so a reader never sees half a file.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
from pathlib import Path

from polyshear.atomic import atomic_path, read_json, write_json, write_text  # noqa: F401  (the cache's writers)
from polyshear.version import __version__


def canonical_json(obj) -> str:
    """Deterministic JSON text of ``obj`` (sorted keys, compact, no NaN)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


PACKAGE = Path(__file__).resolve().parents[1]
_SIMULATOR = ("spec", "sizes", "box", "packing", "neighbors", "forces", "solve/*", "dynamics", "simulate",
              "trajectory", "schema")
# the one pass over the frames; the fits (analysis/fits) come after it, in "results"
_ACCUMULATION = ("sizes", "trajectory", "schema", "analysis/kernels", "analysis/nonaffine", "analysis/fields",
                 "analysis/d2min", "analysis/pipeline", "paper/steps")
_ANALYSIS = ("sizes", "trajectory", "schema", "analysis/*", "paper/steps")
# package modules (paths under polyshear/, no suffix) whose code each step kind runs
CODE = {
    "simulate": _SIMULATOR,
    "synthetic": ("synthetic", "spec", "sizes", "box", "trajectory", "schema", "paper/steps"),
    "accumulate": _ACCUMULATION,
    "results": _ANALYSIS,
    "snapshot": _ANALYSIS,
    "paired": (*_SIMULATOR, *_ANALYSIS, "paired"),
}


def source_fingerprint(paths) -> str:
    """Hash of the Python files' syntax trees with docstrings removed (comments never reach the tree)."""
    digest = hashlib.sha256()
    for path in sorted(Path(p) for p in paths):
        tree = ast.parse(Path(path).read_text())
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                    and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]
        digest.update(path.name.encode() + b"\0" + ast.dump(tree).encode() + b"\0")
    return digest.hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def code_fingerprint(kind: str) -> str:
    """`source_fingerprint` of the modules of ``kind`` (`CODE`); "" for a kind not listed."""
    files = [f for m in CODE.get(kind, ()) for f in sorted(PACKAGE.glob(m + ".py"))]
    return source_fingerprint(files) if files else ""


def step_key(kind: str, params: dict, inputs: tuple[str, ...] = ()) -> str:
    """Hex key of a step: its kind, parameters, input keys, the package version and its code."""
    text = canonical_json(dict(kind=kind, params=params, inputs=list(inputs), version=__version__,
                               code=code_fingerprint(kind)))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


