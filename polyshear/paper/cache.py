"""Content-addressed cache of pipeline steps, and atomic file writes.

A step is identified by its kind, its parameters and the keys of the steps it reads:
``key = sha256(canonical JSON of {kind, params, inputs, polyshear version})[:20]``.
Canonical JSON: sorted keys, no spaces, NaN refused, so equal parameters give equal
bytes. A changed parameter changes the key of that step and of everything downstream,
and nothing else.

An entry is a data file plus a small JSON record (parameters, inputs, wall time) that is
written last: an entry without its record is unfinished and is recomputed (or, for a
simulation, resumed). Every file is written to a temporary name in the same folder and
moved into place with ``os.replace``, so a reader never sees half a file.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from pathlib import Path

from polyshear import __version__


def canonical_json(obj) -> str:
    """Deterministic JSON text of ``obj`` (sorted keys, compact, no NaN)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def step_key(kind: str, params: dict, inputs: tuple[str, ...] = ()) -> str:
    """Hex key of a step: its kind, parameters, input keys and the package version."""
    text = canonical_json(dict(kind=kind, params=params, inputs=list(inputs), version=__version__))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@contextlib.contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was.
    The temporary name keeps the suffix, so libraries that choose a format by
    extension (matplotlib, netCDF) still do.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: Path, obj) -> None:
    """Write ``obj`` as indented JSON atomically (NaN refused: use None)."""
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def read_json(path: Path):
    return json.loads(Path(path).read_text())
