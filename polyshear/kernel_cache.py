"""Numba's on-disk cache of the package's kernels, dropped whenever a kernel source changes.

Numba checks a cached kernel only against its own file's time stamp, not against the
kernels of other modules compiled into it: after an edit of `polyshear.forces` alone, a
cached `polyshear.dissipation.observe_kernel` still runs the old forces code (other bits,
and no error). So importing the package hashes every module that mentions numba; when
the hash differs from the one recorded beside the cache, every cached kernel of the
package is deleted and compiles again on first use. A package folder that cannot be
written (an installed copy, whose kernels Numba caches in the user-wide folder and which
is only ever replaced whole) is left alone.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from polyshear import atomic

PACKAGE = Path(__file__).resolve().parent
RECORD = "numba-kernels.sha256"  # in the package's top __pycache__


def source_digest(package: Path = PACKAGE) -> str:
    """sha256 over the path and bytes of every module under ``package`` that mentions numba."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            digest.update(path.relative_to(package).as_posix().encode() + b"\0" + text + b"\0")
    return digest.hexdigest()


def refresh(package: Path = PACKAGE) -> bool:
    """Delete the cached kernels (``*.nbi``, ``*.nbc``) under ``package`` unless they were
    cached from the kernel sources as they are now; True when they were deleted. Never
    raises for the file system (a read-only or vanishing folder: nothing is done)."""
    record = package / "__pycache__" / RECORD
    try:
        digest = source_digest(package)
        if record.is_file() and record.read_text() == digest:
            return False
        for path in package.glob("**/__pycache__/*.nb[ic]"):
            path.unlink(missing_ok=True)
        record.parent.mkdir(exist_ok=True)
        atomic.write_text(record, digest)
    except OSError:
        return False
    return True
