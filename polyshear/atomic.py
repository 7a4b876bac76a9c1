"""Atomic file writes: every file the package writes appears whole or not at all.

A file is written to a temporary name in the same folder (``.NAME.XXXXXXXX.tmp`` followed
by NAME's suffix, so libraries that choose a format by extension, matplotlib and netCDF,
still do; `TEMPORARY` matches exactly these names), flushed to disk, and moved onto its
name with ``os.replace``; on any exception the temporary file is removed and the old file,
if any, is left as it was. A process killed mid-write leaves its temporary file behind:
`remove_stale` deletes such leftovers under a folder.

The temporary file is created with ``os.open(..., 0o666)``, so the file gets the mode a
plain ``open()`` would give it (``0o666 & ~umask``), not `tempfile.mkstemp`'s 0600.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
from pathlib import Path

# ".NAME.<8 random chars>.tmp<NAME's suffix>" (the random part: `_temporary_name`, or
# `tempfile.mkstemp`'s alphabet, which earlier versions used)
TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp(\.[^./]+)?$")


def fsync(path) -> None:
    """Flush a file's data, or a folder's entries (a rename is durable only once its folder is synced)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _create_temporary(path: Path) -> Path:
    """Create (exclusively, mode 0o666 & ~umask) an empty temporary file beside ``path``."""
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp{path.suffix}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(f"no free temporary name beside {path}")


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; when the block ends without an exception,
    sync it and move it onto ``path``. The folder is created if missing."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _create_temporary(path)
    try:
        yield tmp
        fsync(tmp)
        os.replace(tmp, path)
        fsync(path.parent)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write(path, write) -> None:
    """Call ``write(file)`` on a binary file object that becomes ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            write(f)


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path, obj) -> None:
    """Write ``obj`` as indented JSON atomically (NaN refused: use None)."""
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def read_json(path):
    return json.loads(Path(path).read_text())


def stale_temporaries(folder) -> list[Path]:
    """Regular files under ``folder`` (recursively) named like our temporary files."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.rglob(".*.tmp*") if TEMPORARY.match(p.name) and p.is_file()
                  and not p.is_symlink())


def remove_stale(folder) -> list[Path]:
    """Delete `stale_temporaries` of ``folder``; the caller makes sure no writer of its own is
    running there. Returns the files removed."""
    removed = []
    for p in stale_temporaries(folder):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            removed.append(p)
    return removed
