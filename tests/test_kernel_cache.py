"""Numba's cached kernels are dropped when any kernel source changes (`polyshear.kernel_cache`)."""

import subprocess
import sys

from pathlib import Path

from polyshear import kernel_cache


def package(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "a.py").write_text("import numba\n")
    (root / "sub" / "b.py").write_text("import numba  # calls a's kernels\n")
    (root / "plain.py").write_text("x = 1\n")
    return root


def cached(root):
    for name in ("sub/__pycache__/b.f-1.py311.nbi", "sub/__pycache__/b.f-1.py311.1.nbc", "__pycache__/a.g-2.nbi"):
        (root / name).write_bytes(b"compiled")
    return sorted(p.name for p in root.glob("**/*.nb[ic]"))


def test_caches_go_when_a_kernel_source_changes_and_only_then(tmp_path):
    root = package(tmp_path)
    cached(root)
    assert kernel_cache.refresh(root)  # no record yet: the caches' sources are unknown
    assert list(root.glob("**/*.nb[ic]")) == []
    kept = cached(root)
    assert not kernel_cache.refresh(root)  # same sources: kept
    (root / "plain.py").write_text("x = 2\n")  # not a kernel module
    assert not kernel_cache.refresh(root) and sorted(p.name for p in root.glob("**/*.nb[ic]")) == kept
    (root / "a.py").write_text("import numba\n# an edit of another module's kernel\n")
    assert kernel_cache.refresh(root)
    assert list(root.glob("**/*.nb[ic]")) == [] and (root / "plain.py").exists()
    assert (root / "__pycache__" / kernel_cache.RECORD).read_text() == kernel_cache.source_digest(root)


def test_a_folder_that_cannot_be_written_is_left_alone(tmp_path, monkeypatch):
    root = package(tmp_path)
    kept = cached(root)

    def refused(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "unlink", refused)  # as in a read-only site-packages (the tests run as root)
    monkeypatch.setattr(Path, "mkdir", refused)
    assert not kernel_cache.refresh(root)
    assert sorted(p.name for p in root.glob("**/*.nb[ic]")) == kept


def test_a_vanished_folder_is_not_an_error(tmp_path):
    assert not kernel_cache.refresh(tmp_path / "absent")


def test_importing_the_package_records_its_kernel_sources():
    code = "import polyshear.kernel_cache as k; print(open(k.PACKAGE / '__pycache__' / k.RECORD).read())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == kernel_cache.source_digest(kernel_cache.PACKAGE)
