"""polyshear.atomic: file modes under the umask, the temporary-name pattern, stale leftovers."""

import os

import pytest

from polyshear import atomic


@pytest.fixture
def umask():
    saved = os.umask(0o022)
    os.umask(saved)

    def set_mask(mask):
        os.umask(mask)

    yield set_mask
    os.umask(saved)


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077, 0o027])
def test_written_files_get_the_mode_open_would_give(tmp_path, umask, mask):
    umask(mask)
    atomic.write_text(tmp_path / "a.txt", "x")
    atomic.atomic_write(tmp_path / "b.bin", lambda f: f.write(b"y"))
    with open(tmp_path / "plain.txt", "w") as f:
        f.write("z")
    expected = 0o666 & ~mask
    assert (tmp_path / "plain.txt").stat().st_mode & 0o777 == expected
    for name in ("a.txt", "b.bin"):
        assert (tmp_path / name).stat().st_mode & 0o777 == expected, name


def test_temporary_names_match_the_pattern_and_only_they_are_stale(tmp_path):
    seen = []
    with atomic.atomic_path(tmp_path / "fig1a.pdf") as tmp:
        seen.append(tmp)
        assert atomic.TEMPORARY.match(tmp.name) and tmp.suffix == ".pdf"
        assert atomic.stale_temporaries(tmp_path) == [tmp]
        tmp.write_text("pdf")
    assert atomic.stale_temporaries(tmp_path) == []
    # a killed writer's leftovers, in sub-folders too, and files that only look similar
    (tmp_path / "cache" / "simulate").mkdir(parents=True)
    stale = [tmp_path / ".fig2a.pdf.k3j_x9ab.tmp.pdf", tmp_path / "cache" / "simulate" / ".abc.nc.0a1b2c3d.tmp.nc",
             tmp_path / ".numbers.json.zz99yy88.tmp.json"]
    keep = [tmp_path / "fig1a.pdf", tmp_path / ".fig2a.pdf.tmp.pdf", tmp_path / "x.tmp.pdf",
            tmp_path / ".hidden", tmp_path / "cache" / "simulate" / "abc.nc.partial"]
    for p in stale + keep:
        p.write_text("x")
    assert atomic.stale_temporaries(tmp_path) == sorted(stale)
    assert sorted(atomic.remove_stale(tmp_path)) == sorted(stale)
    assert all(p.exists() for p in keep) and not any(p.exists() for p in stale)


def test_failed_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "out.json"
    atomic.write_json(target, {"a": 1})
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert atomic.read_json(target) == {"a": 1} and [p.name for p in tmp_path.iterdir()] == ["out.json"]
