"""Value checks at open (polyshear.validate): each inconsistency the file itself reveals is
refused with one line naming the variable and the frame; the kernels' wrappers refuse
what would make them index out of bounds."""

import numpy as np
import pytest

from polyshear import validate
from polyshear.analysis import d2min, fields
from polyshear.errors import InputError
from polyshear.synthetic import synthetic_trajectory
from polyshear.trajectory import open_trajectory


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    ds = synthetic_trajectory(n=80, n_frames=8, noise=0.01, first_strain=0.3, seed=1)
    path = tmp_path_factory.mktemp("v") / "t.nc"
    ds.to_netcdf(path)
    return ds, path


def mutated(clean, tmp_path, change, **encoding):
    ds = clean[0].copy(deep=True)
    change(ds)
    path = tmp_path / "m.nc"
    ds.to_netcdf(path, encoding=encoding or None)
    return path


def test_the_clean_file_opens_and_passes(clean):
    with open_trajectory(clean[1]) as ds:
        assert ds.sizes["frame"] == 8


def _set(name, index, value):
    def change(ds):
        ds[name].values[index] = value
    return change


def _attr(name, value):
    def change(ds):
        ds.attrs[name] = value
    return change


CASES = [
    ("nan position", _set("position", (3, 5, 0), np.nan), r"position at frame 3 \(particle 5\) is not finite"),
    ("inf position", _set("position", (2, 1, 1), np.inf), r"position at frame 2 \(particle 1\) is not finite"),
    ("outside", _set("position", (4, 0, 0), 1e6), r"position at frame 4 \(particle 0\) lies outside"),
    ("negative", _set("position", (0, 7, 1), -0.5), r"position at frame 0 \(particle 7\) lies outside"),
    ("image jump", _set("image", (5, 9, 0), 5), r"image at frame 5 \(particle 9\) moves the disk"),
    ("image jump y", _set("image", (6, 2, 1), -1), r"image at frame 6 \(particle 2\) moves the disk"),
    ("le_offset zero", _set("le_offset", slice(None), 0.0), r"le_offset at frame 0"),
    ("strain", _set("strain", 4, 0.9), r"strain at frame 4"),
    ("step", _set("step", 2, 7), r"step at frame 2"),
    ("box doubled", lambda ds: ds.attrs.update(box_length=2 * ds.attrs["box_length"]), r"phi"),
    ("box nan", _attr("box_length", np.nan), r"box_length must be finite"),
    ("box negative", _attr("box_length", -30.0), r"box_length must be finite"),
    ("phi", _attr("phi", 0.5), r"attribute phi"),
    ("radius negative", _set("radius", 4, -1.0), r"radius must be finite and > 0 \(particle 4"),
    ("radius nan", _set("radius", 0, np.nan), r"radius must be finite and > 0 \(particle 0"),
    ("alpha", _attr("alpha", 1.5), r"alpha"),
    ("distribution", _attr("distribution", "bidisperse"), r"bidisperse"),
    ("record_every", _attr("record_every", 0.01), r"step|strain_per_step|steps_per_frame"),
    ("n", _attr("n", 81), r"attribute n = 81"),
    ("strain_rate", _attr("strain_rate", np.nan), r"recorded parameters are invalid"),
]


@pytest.mark.parametrize("name,change,match", CASES, ids=[c[0] for c in CASES])
def test_each_inconsistency_is_refused_in_one_line(clean, tmp_path, name, change, match):
    path = mutated(clean, tmp_path, change)
    with pytest.raises(InputError, match=match) as err:
        open_trajectory(path).close()
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_shuffled_frames_are_refused(clean, tmp_path):
    ds = clean[0].isel(frame=[0, 1, 3, 2, 4, 5, 6, 7])
    ds = ds.assign_coords(frame=("frame", np.arange(8), clean[0].frame.attrs))
    path = tmp_path / "s.nc"
    ds.to_netcdf(path)
    with pytest.raises(InputError, match="step at frame 2"):
        open_trajectory(path)


def test_zero_particles_are_refused(clean, tmp_path):
    path = tmp_path / "z.nc"
    clean[0].isel(particle=slice(0, 0)).to_netcdf(path)
    with pytest.raises(InputError, match="0 particle"):
        open_trajectory(path)


def test_streaming_over_chunks_finds_a_jump_across_a_chunk_boundary(clean, tmp_path):
    path = mutated(clean, tmp_path, _set("image", (4, 3, 0), 1))
    for chunk in (1, 2, 3, 4, 8):
        with pytest.raises(InputError, match=r"image at frame 4 \(particle 3\)"):
            open_trajectory(path, chunks={"frame": chunk})


def test_validate_false_skips_only_the_per_frame_pass(clean, tmp_path):
    path = mutated(clean, tmp_path, _set("position", (3, 5, 0), np.nan))
    with open_trajectory(path, validate=False) as ds:  # trusted: not read frame by frame
        assert np.isnan(ds.position.values[3, 5, 0])
    path = mutated(clean, tmp_path, _attr("box_length", np.nan))
    with pytest.raises(InputError, match="box_length"):  # the header is always checked
        open_trajectory(path, validate=False)


def test_a_flipped_byte_in_a_compressed_chunk_is_one_line(clean, tmp_path):
    path = mutated(clean, tmp_path, lambda ds: None, position=dict(zlib=True, complevel=1, chunksizes=(8, 80, 2)))
    data = bytearray(path.read_bytes())
    # the compressed chunk lies after the header; corrupt its middle
    size = len(data)
    for k in range(size // 2, size // 2 + 64):
        data[k] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="damaged|not a readable") as err:
        open_trajectory(path)
    assert "\n" not in str(err.value)


def test_kernel_wrappers_refuse_unchecked_positions():
    rng = np.random.default_rng(0)
    L = 20.0
    pos = rng.random((60, 2)) * L
    disp = np.zeros_like(pos)
    radius = np.full(60, 0.8)
    for bad_pos, bad_shift, bad_radius in [((3, 0, np.nan), 0.0, None), ((3, 1, L), 0.0, None),
                                            ((2, 0, -1e-9), 0.0, None), (None, np.nan, None),
                                            (None, L, None), (None, 0.0, np.nan), (None, 0.0, -1.0)]:
        p, r = pos.copy(), radius.copy()
        if bad_pos:
            p[bad_pos[:2]] = bad_pos[2]
        if bad_radius is not None:
            r[5] = bad_radius
        with pytest.raises(InputError):
            d2min.d2min_frame(p, disp, r, L, bad_shift)
        with pytest.raises(InputError):
            validate.check_kernel_input(p, L, bad_shift, r, disp)
    bad = pos.copy()
    bad[7, 0] = np.nan
    classes = fields.reference_classes(radius, ((0.7, 0.9),))
    grid = fields.FieldGrid(r_max=8.0, n_r=4, n_theta=8, xy_extent=4.0, n_xy=4)
    with pytest.raises(InputError):  # the jitted kernel itself refuses: fields.bin_pairs lets NaN through
        fields.bin_pairs(bad, disp, L, [0.0], classes, grid)
    with pytest.raises(InputError):
        fields.bin_pairs(pos, disp, L, [np.nan], classes, grid)


def test_in_memory_dataset_with_nan_gives_an_error_not_a_crash(clean):
    from polyshear.analysis import AnalysisOptions, FieldGrid

    ds = clean[0].copy(deep=True)
    ds.position.values[2, 4, 0] = np.nan
    grid = FieldGrid(r_max=6.0, n_r=4, n_theta=8, xy_extent=4.0, n_xy=4)
    with pytest.raises(InputError):
        ds.polyshear.analyze(AnalysisOptions(grid=grid, far_offset=1.0, far_max=6.0, n_blocks=2,
                                             reference_ranges=((0.5, 5.0),), radius_bins=3))


def test_missing_file_messages_name_a_partial_run(tmp_path):
    (tmp_path / "run.nc.partial").mkdir()
    with pytest.raises(InputError, match="unfinished simulation.*--out .*run.nc"):
        open_trajectory(tmp_path / "run.nc.partial")
    with pytest.raises(InputError, match="holds an unfinished run"):
        open_trajectory(tmp_path / "run.nc")
    with pytest.raises(InputError, match="no such trajectory file"):
        open_trajectory(tmp_path / "other.nc")
