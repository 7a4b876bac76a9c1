"""Exports: the sheared-cell geometry, then every export read back by the tool it is for
(gsd, freud, MDAnalysis) and compared with the source; bad input; LICENSE and CITATION.cff.

Two sources: a synthetic trajectory whose strain crosses both 0.5 (where the tilt jumps)
and 1 (where the stored offset wraps), with noise so that images are nonzero in x and y,
and a real simulation whose strain reaches 1.1.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import netCDF4
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import polyshear
from polyshear import box, export, synthetic
from polyshear.cli import main
from polyshear.errors import InputError
from polyshear.export import common
from polyshear.simulate import run_simulation
from polyshear.spec import SimulationSpec

ROOT = Path(__file__).resolve().parent.parent
F32 = 2.0**-23  # float32 relative rounding (one ulp at 1)


# --- the geometry --------------------------------------------------------------------


@st.composite
def lees_edwards_frames(draw):
    """(L, strain, wrapped positions (N, 2) in [0, L)², images (N, 2)) at strains up to 60."""
    L = draw(st.floats(2.0, 200.0))
    strain = draw(st.floats(0.0, 60.0))
    n = draw(st.integers(1, 20))
    inside = st.floats(0.0, 1.0, exclude_max=True)
    pos = np.array(draw(st.lists(st.tuples(inside, inside), min_size=n, max_size=n))) * L
    pos[pos >= L] = 0.0  # a fraction just below 1 can round up to L
    counts = st.integers(-50, 50)
    img = np.array(draw(st.lists(st.tuples(counts, counts), min_size=n, max_size=n)), dtype=np.int64)
    return L, strain, pos, img


@given(frame=lees_edwards_frames(), origin=st.sampled_from(["corner", "centre"]))
def test_sheared_cell_frame_is_inside_its_cell_and_unwraps_exactly(frame, origin):
    L, strain, pos, img = frame
    s = box.offset(strain, L)
    u = box.unwrap(pos, img, L, s)
    c = 0.5 * L if origin == "centre" else 0.0
    new, new_img, t = common.sheared_cell_frame(pos, img, L, s, origin_shift=c)
    assert -L / 2 <= t < L / 2 and math.isclose((s - t) / L, round((s - t) / L), abs_tol=1e-9)
    assert new_img.dtype == np.int64
    y = new[:, 1]
    row_start = -c + (t / L) * y
    assert np.all((y >= -c) & (y < L - c))
    assert np.all((new[:, 0] >= row_start) & (new[:, 0] < row_start + L))
    tol = 1e-13 * L * (10 + np.abs(img).max())
    np.testing.assert_allclose(new[:, 0] + new_img[:, 0] * L + new_img[:, 1] * t, u[:, 0] - c, rtol=0, atol=tol)
    np.testing.assert_allclose(new[:, 1] + new_img[:, 1] * L, u[:, 1] - c, rtol=0, atol=tol)


def test_tilt_jumps_at_half_integer_strain_and_not_at_integers():
    L = 10.0
    tilts = [common.tilt_offset(box.offset(g, L), L) / L for g in (0.49, 0.51, 0.99, 1.01)]
    np.testing.assert_allclose(tilts, [0.49, -0.49, -0.01, 0.01], atol=1e-12)


# --- sources -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    """{"synthetic": path, "simulated": path}: trajectory files whose strain crosses 0.5 and 1."""
    folder = tmp_path_factory.mktemp("sources")
    syn = synthetic.synthetic_trajectory(n=60, n_frames=10, record_every=0.1, first_strain=0.35, noise=1.0, seed=2)
    syn.to_netcdf(folder / "synthetic.nc")
    spec = SimulationSpec(alpha=2.0, n=60, strain_rate=1e-2, strain=1.1, record_every=0.05, transient=0.02,
                          dissipation="mean-field", contact_law="harmonic", seed=4)
    run_simulation(spec, folder / "simulated.nc", progress=False)
    return {"synthetic": folder / "synthetic.nc", "simulated": folder / "simulated.nc"}


def source_arrays(path):
    """Radius, positions, unwrapped positions, offsets, steps, strains and times of a trajectory file."""
    with polyshear.open_trajectory(path) as ds:
        ds = ds.load()
        L = float(ds.attrs["box_length"])
        s = ds["le_offset"].values
        out = dict(L=L, radius=ds["radius"].values, position=ds["position"].values, image=ds["image"].values,
                   le_offset=s, step=ds["step"].values, strain=ds["strain"].values, time=ds["time"].values,
                   unwrapped=box.unwrap(ds["position"].values, ds["image"].values, L, s))
    assert np.abs(out["image"]).max(axis=(0, 1)).min() > 0  # images occur in x and in y
    assert out["strain"][0] < 0.5 < 1.0 < out["strain"][-1]
    return out


KINDS = ["synthetic", "simulated"]


# --- GSD -----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_gsd_round_trip(sources, kind, tmp_path):
    hoomd = pytest.importorskip("gsd.hoomd")
    src = source_arrays(sources[kind])
    L = src["L"]
    out = tmp_path / "t.gsd"
    with polyshear.open_trajectory(sources[kind]) as ds:
        assert ds.polyshear.to_gsd(out) == out
    worst = 0.0
    with hoomd.open(str(out)) as traj:
        assert len(traj) == src["step"].shape[0]
        for k, frame in enumerate(traj):
            lx, ly, lz, xy, xz, yz = (float(v) for v in frame.configuration.box)
            assert frame.configuration.dimensions == 2 and lz == 0 and xz == yz == 0
            assert lx == ly == np.float32(L)
            assert -0.5 <= xy < 0.5
            t = xy * L  # the tilt is the offset modulo L
            assert abs((src["le_offset"][k] - t) / L - round((src["le_offset"][k] - t) / L)) < 1e-6
            assert frame.configuration.step == src["step"][k]
            np.testing.assert_array_equal(frame.particles.diameter, (2 * src["radius"]).astype(np.float32))
            p = frame.particles.position.astype(np.float64)
            img = frame.particles.image.astype(np.float64)
            assert np.all(p[:, 2] == 0) and np.all(img[:, 2] == 0)
            assert np.all((p[:, 1] >= -ly / 2) & (p[:, 1] < ly / 2))  # HOOMD's "inside the box"
            assert np.all((p[:, 0] >= -lx / 2 + xy * p[:, 1]) & (p[:, 0] < lx / 2 + xy * p[:, 1]))
            unwrapped = np.stack([p[:, 0] + img[:, 0] * lx + xy * img[:, 1] * ly, p[:, 1] + img[:, 1] * ly], axis=1)
            diff = np.abs(unwrapped - (src["unwrapped"][k] - L / 2)).max()
            worst = max(worst, diff)
            assert diff < 4 * F32 * L * (1 + np.abs(img).max())
            assert frame.log["polyshear/strain"][0] == src["strain"][k]
            assert frame.log["polyshear/time"][0] == src["time"][k]
            assert frame.log["polyshear/le_offset"][0] == src["le_offset"][k]
        record = json.loads(bytes(traj[len(traj) - 1].log["polyshear/provenance"]))
    assert record["program"] == "polyshear" and record["polyshear_version"] == polyshear.__version__
    assert record["source"] == str(sources[kind].resolve()) and record["source_attributes"]["box_length"] == L
    print(f"{kind}: GSD unwrapped positions within {worst:.2e} <R> of the source")


@pytest.mark.parametrize("kind", KINDS)
def test_freud_wraps_gsd_positions_to_themselves_and_unwraps_them(sources, kind, tmp_path):
    hoomd = pytest.importorskip("gsd.hoomd")
    freud = pytest.importorskip("freud")
    src = source_arrays(sources[kind])
    out = tmp_path / "t.gsd"
    export.export_file(sources[kind], "gsd", out)
    with hoomd.open(str(out)) as traj:
        for k, frame in enumerate(traj):
            fbox = freud.box.Box.from_box(frame.configuration.box, dimensions=frame.configuration.dimensions)
            assert fbox.is2D
            p = frame.particles.position
            np.testing.assert_allclose(fbox.wrap(p), p, rtol=0, atol=4 * F32 * src["L"])
            u = fbox.unwrap(p, frame.particles.image)[:, :2]
            np.testing.assert_allclose(u, src["unwrapped"][k] - src["L"] / 2, rtol=0,
                                       atol=4 * F32 * np.abs(src["unwrapped"]).max() + 4 * F32 * src["L"])


def test_float32_rounding_onto_the_upper_edge_is_moved_inside():
    from polyshear.export.gsd_format import inside_float32

    box32 = np.array([10, 10, 0, 0.25, 0, 0], dtype=np.float32)
    pos = np.array([[0.0, 5.0, 0], [1.0, -5.0 - 1e-6, 0], [5.0 + 0.25 * 1.0, 1.0, 0]], dtype=np.float32)
    inside = inside_float32(pos.copy(), box32)
    assert np.all((inside[:, 1] >= -5) & (inside[:, 1] < 5))
    y = inside[:, 1].astype(np.float64)
    assert np.all(inside[:, 0] < 5 + 0.25 * y) and np.all(inside[:, 0] >= -5 + 0.25 * y)
    assert np.abs(inside - pos).max() < 1e-5


# --- AMBER ---------------------------------------------------------------------------


def mda_universe(path, n):
    mda = pytest.importorskip("MDAnalysis")
    u = mda.Universe.empty(n, trajectory=False)
    u.load_new(str(path), format="NCDF")
    return u


@pytest.mark.parametrize("kind", KINDS)
def test_amber_round_trip_through_mdanalysis(sources, kind, tmp_path):
    from MDAnalysis.lib.distances import apply_PBC

    src = source_arrays(sources[kind])
    L, n = src["L"], src["radius"].shape[0]
    out = tmp_path / "t.ncdf"
    with polyshear.open_trajectory(sources[kind]) as ds:
        ds.polyshear.to_amber(out)
    u = mda_universe(out, n)
    assert u.trajectory.n_frames == src["step"].shape[0]
    worst = 0.0
    for k, ts in enumerate(u.trajectory):
        t = common.tilt_offset(src["le_offset"][k], L)
        np.testing.assert_allclose(ts.triclinic_dimensions, [[L, 0, 0], [t, L, 0], [0, 0, L]], rtol=0, atol=1e-4)
        a, b, c, alpha, beta, gamma = ts.dimensions
        assert alpha == beta == 90 and math.isclose(gamma, math.degrees(math.atan2(L, t)), rel_tol=1e-6)
        assert math.isclose(b, math.hypot(L, t), rel_tol=1e-6) and a == c == np.float32(L)
        assert ts.time == np.float32(src["time"][k])
        p = ts.positions.astype(np.float64)
        assert np.all(p[:, 2] == 0)
        # the same point modulo the box side in x, the same y; inside the sheared cell
        np.testing.assert_allclose(p[:, 1], src["position"][k][:, 1], rtol=0, atol=F32 * L)
        shift = (p[:, 0] - src["position"][k][:, 0]) / L
        worst = max(worst, np.abs(shift - np.round(shift)).max() * L, np.abs(p[:, 1] - src["position"][k][:, 1]).max())
        np.testing.assert_allclose(shift, np.round(shift), rtol=0, atol=2 * F32)
        np.testing.assert_allclose(apply_PBC(ts.positions, ts.dimensions), ts.positions, rtol=0, atol=4 * F32 * L)
    with netCDF4.Dataset(out) as nc:
        np.testing.assert_array_equal(nc["radius"][:], src["radius"])
        np.testing.assert_array_equal(nc["strain"][:], src["strain"])
        np.testing.assert_array_equal(nc["step"][:], src["step"])
    print(f"{kind}: AMBER positions within {worst:.2e} <R> of the source (modulo L in x)")


@pytest.mark.parametrize("kind", KINDS)
def test_amber_unwrapped_positions_are_the_continuous_ones(sources, kind, tmp_path):
    src = source_arrays(sources[kind])
    out = tmp_path / "u.nc"
    assert main(["export", str(sources[kind]), "--format", "amber", "--unwrapped", "--out", str(out)]) == 0
    u = mda_universe(out, src["radius"].shape[0])
    for k, ts in enumerate(u.trajectory):
        expected = src["unwrapped"][k]
        np.testing.assert_allclose(ts.positions[:, :2], expected, rtol=0, atol=F32 * (np.abs(expected).max() + 1))


def test_amber_file_follows_the_convention(sources, tmp_path):
    out = tmp_path / "t.ncdf"
    export.export_file(sources["synthetic"], "amber", out)
    with netCDF4.Dataset(out) as nc:
        assert nc.file_format == "NETCDF3_64BIT_OFFSET"
        assert nc.Conventions == "AMBER" and nc.ConventionVersion == "1.0"
        assert nc.program == "polyshear" and nc.programVersion == polyshear.__version__
        assert nc.source == str(sources["synthetic"].resolve()) or len(str(sources["synthetic"].resolve())) > 80
        assert nc.dimensions["frame"].isunlimited()
        assert {d: len(v) for d, v in nc.dimensions.items() if d != "frame"} == dict(
            atom=60, spatial=3, cell_spatial=3, cell_angular=3, label=5)
        assert b"".join(nc["spatial"][:].tolist()) == b"xyz" and b"".join(nc["cell_spatial"][:].tolist()) == b"abc"
        labels = [b"".join(row.tolist()).strip() for row in nc["cell_angular"][:].filled()]
        assert labels == [b"alpha", b"beta", b"gamma"]
        assert nc["coordinates"].dtype == np.float32 and nc["coordinates"].dimensions == ("frame", "atom", "spatial")
        assert nc["coordinates"].units == nc["cell_lengths"].units == "angstrom" and nc["time"].units == "picosecond"
        assert nc["cell_angles"].units == "degree"
        long = [k for k in nc.ncattrs() if isinstance(nc.getncattr(k), str) and len(nc.getncattr(k)) > 80]
        assert not long


# --- streaming, atomicity, bad input -------------------------------------------------


@pytest.mark.parametrize("fmt", ["gsd", "amber"])
def test_small_blocks_give_the_same_file_contents(sources, fmt, tmp_path, monkeypatch):
    pytest.importorskip("gsd.hoomd")
    whole, blocks = tmp_path / f"whole.{fmt}", tmp_path / f"blocks.{fmt}"
    export.export_file(sources["synthetic"], fmt, whole)
    monkeypatch.setattr(common, "BLOCK_BYTES", 16 * 60 * 3)  # three frames at a time
    export.export_file(sources["synthetic"], fmt, blocks)
    if fmt == "amber":
        with netCDF4.Dataset(whole) as a, netCDF4.Dataset(blocks) as b:
            for name in a.variables:
                np.testing.assert_array_equal(a[name][:], b[name][:])
    else:
        import gsd.hoomd

        with gsd.hoomd.open(str(whole)) as a, gsd.hoomd.open(str(blocks)) as b:
            for fa, fb in zip(a, b, strict=True):
                np.testing.assert_array_equal(fa.particles.position, fb.particles.position)
                np.testing.assert_array_equal(fa.particles.image, fb.particles.image)
                np.testing.assert_array_equal(fa.configuration.box, fb.configuration.box)


@pytest.mark.parametrize("fmt", ["gsd", "amber"])
def test_a_failure_midway_leaves_nothing(sources, fmt, tmp_path):
    pytest.importorskip("gsd.hoomd")
    with polyshear.open_trajectory(sources["synthetic"]) as ds:
        bad = ds.load().copy(deep=True)
    bad["position"][7, 3, 0] = np.nan
    out = tmp_path / "out" / f"t.{fmt}"
    out.parent.mkdir()
    writer = export.to_gsd if fmt == "gsd" else export.to_amber
    with pytest.raises(InputError, match="not finite"):
        writer(bad, out)
    assert list(out.parent.iterdir()) == []


def test_an_existing_file_is_kept_unless_overwrite(sources, tmp_path):
    out = tmp_path / "t.ncdf"
    out.write_text("keep me")
    with polyshear.open_trajectory(sources["synthetic"]) as ds:
        with pytest.raises(InputError, match="exists"):
            ds.polyshear.to_amber(out)
        assert out.read_text() == "keep me"
        ds.polyshear.to_amber(out, overwrite=True)
    with netCDF4.Dataset(out) as nc:
        assert nc.Conventions == "AMBER"


def test_a_subset_of_particles_and_frames_exports(sources, tmp_path):
    out = tmp_path / "sub.ncdf"
    with polyshear.open_trajectory(sources["synthetic"]) as ds:
        sub = ds.isel(particle=slice(0, 10), frame=slice(2, 5))
        sub.polyshear.to_amber(out)
        radius = sub["radius"].values
    u = mda_universe(out, 10)
    assert u.trajectory.n_frames == 3
    with netCDF4.Dataset(out) as nc:
        np.testing.assert_array_equal(nc["radius"][:], radius)


def listing(folder):
    return sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in folder.iterdir())


@pytest.mark.parametrize("case, flags, message", [
    ("unknown format", ["--format", "xyz"], "invalid choice: 'xyz'"),
    ("missing trajectory", ["--format", "gsd"], "no such trajectory file"),
    ("existing output", ["--format", "amber"], "exists; pass overwrite=True (--overwrite)"),
    ("missing folder", ["--format", "amber"], "does not exist"),
    ("unwrapped gsd", ["--format", "gsd", "--unwrapped"], "unwrapped positions are an AMBER option"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(sources, tmp_path, capsys, case, flags, message):
    folder = tmp_path / "work"
    folder.mkdir()
    traj, out = folder / "t.nc", folder / "out.file"
    traj.write_bytes(sources["synthetic"].read_bytes())
    if case == "missing trajectory":
        traj = folder / "missing.nc"
    if case == "existing output":
        out.write_text("old")
    if case == "missing folder":
        out = folder / "nowhere" / "out.file"
    before = listing(folder)
    argv = ["export", str(traj), *flags, "--out", str(out)]
    if case == "existing output":  # once end to end, as a user runs it
        proc = subprocess.run([sys.executable, "-m", "polyshear", *argv], capture_output=True, text=True, cwd=tmp_path)
        code, err = proc.returncode, proc.stderr
    else:
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
        err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert listing(folder) == before


def test_missing_gsd_package_is_a_clear_input_error(sources, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "gsd", None)
    monkeypatch.setitem(sys.modules, "gsd.hoomd", None)
    with pytest.raises(InputError, match="needs the gsd package"):
        export.export_file(sources["synthetic"], "gsd", tmp_path / "t.gsd")
    assert list(tmp_path.iterdir()) == []


def test_the_accessor_forwards_carry_their_own_docstrings():
    from polyshear.analysis.accessor import PolyshearAccessor

    for name in ("to_gsd", "to_amber"):
        doc = getattr(PolyshearAccessor, name).__doc__
        assert "Parameters" in doc and "Returns" in doc and "overwrite" in doc


# --- LICENSE and CITATION.cff --------------------------------------------------------


def test_license_and_citation_match_pyproject():
    yaml = pytest.importorskip("yaml")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the polyshear developers" in text
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and {"message", "title", "authors"} <= set(cff)
    assert cff["version"] == project["version"] and cff["license"] == "MIT"
    assert cff["authors"] == [{"name": "the polyshear developers"}]
    (paper,) = cff["references"]
    assert paper["type"] == "article" and paper["title"].startswith("Effects of Polydispersity")
    assert [a["family-names"] for a in paper["authors"]] == ["Jiang", "Sussman", "Weeks"]
