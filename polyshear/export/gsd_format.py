"""Trajectory → GSD (HOOMD-blue's ``hoomd`` schema), for HOOMD, freud and OVITO.

One GSD frame per trajectory frame, written with the ``gsd`` package (an optional
dependency, imported only here):

- ``configuration/dimensions`` = 2; ``configuration/box`` = [L, L, 0, t/L, 0, 0]: HOOMD
  takes Lz = 0 for a 2D box, and its tilt factor xy makes the second box vector
  a₂ = (xy·Ly, Ly), so xy = t/L with t the Lees–Edwards offset of the frame reduced to
  [−L/2, L/2) (`polyshear.export.common.tilt_offset`), i.e. xy ∈ [−0.5, 0.5).
- ``particles/position``: HOOMD's box is centred on the origin, so positions are
  polyshear's minus (L/2, L/2), wrapped into the tilted box (−L/2 + xy·y ≤ x < L/2 + xy·y),
  z = 0; single precision, as HOOMD and OVITO read it.
- ``particles/image``: with HOOMD's x_u = x + i_x L + xy i_y L, y_u = y + i_y L the
  unwrapped positions are exactly polyshear's unwrapped positions minus (L/2, L/2), in
  every frame (so displacements between frames are polyshear's). In that frame the
  imposed flow is u = γ̇ (y + L/2) x̂.
- ``particles/diameter`` = 2R; one particle type ``A``; ``configuration/step`` = the
  integration step of the frame.
- ``log/polyshear/strain``, ``log/polyshear/time`` (τ), ``log/polyshear/le_offset``
  (polyshear's s ∈ [0, L)) per frame, as float64; ``log/polyshear/provenance`` in frame 0:
  the JSON of `polyshear.export.common.provenance` as UTF-8 bytes (uint8), read with
  ``json.loads(bytes(frame.log["polyshear/provenance"]))`` (a string chunk would be the
  natural type, but gsd 5.0's reader fails on a string log chunk absent from later frames).

Lengths are in ⟨R⟩ and time in τ = b⟨R⟩/k: HOOMD's units are whatever the user says.
"""

from __future__ import annotations

import json

import numpy as np

from polyshear.atomic import atomic_path
from polyshear.errors import InputError
from polyshear.export import common

CONVENTION = ("HOOMD box [L, L, 0, xy, 0, 0], xy = t/L with t the Lees-Edwards offset reduced to [-L/2, L/2); "
              "positions and unwrapped positions (HOOMD images) = polyshear's minus (L/2, L/2); z = 0; "
              "diameter = 2R; lengths in <R>, time in tau = b<R>/k")


def _import_gsd():
    try:
        import gsd.hoomd
    except ImportError:
        raise InputError("GSD export needs the gsd package: pip install gsd (or polyshear[export])") from None
    return gsd.hoomd


def inside_float32(pos32: np.ndarray, box32: np.ndarray) -> np.ndarray:
    """Move float32 positions that rounding put on or past the box's upper edges back inside, by one ulp.

    HOOMD refuses a particle outside its box; a coordinate within half an ulp below an
    edge rounds onto it. ``box32`` is the float32 [Lx, Ly, Lz, xy, xz, yz].
    """
    L, xy = float(box32[0]), float(box32[3])
    half = np.float32(0.5 * L)
    y = pos32[:, 1]
    for _ in range(4):
        out = (y >= half) | (y < -half)
        if not out.any():
            break
        y[out] = np.nextafter(y[out], np.where(y[out] >= half, -np.inf, np.inf).astype(np.float32))
    x = pos32[:, 0]
    for _ in range(4):
        lo = -0.5 * L + xy * y.astype(np.float64)
        high, low = x >= lo + L, x < lo
        if not (high.any() or low.any()):
            break
        x[high] = np.nextafter(x[high], np.float32(-np.inf))
        x[low] = np.nextafter(x[low], np.float32(np.inf))
    return pos32


def write_gsd(ds, path, overwrite: bool = False, source=None):
    """Write trajectory ``ds`` as a GSD file at ``path`` (module docstring); returns the path.

    Frames are read and written one block at a time; the file appears only when complete
    (`polyshear.atomic.atomic_path`). Raises `InputError` if ``path`` exists and
    ``overwrite`` is false, or if ``gsd`` is not installed.
    """
    hoomd = _import_gsd()
    L = common.check_source(ds)
    path = common.check_target(path, overwrite)
    diameter = (2.0 * np.asarray(ds["radius"].values, dtype=np.float64)).astype(np.float32)
    n = diameter.shape[0]
    record = common.provenance(ds, "gsd", CONVENTION, source)
    with atomic_path(path) as tmp:
        with hoomd.open(str(tmp), "w") as traj:
            for start, block in common.frame_blocks(ds):
                for j in range(block["step"].shape[0]):
                    frame = hoomd.Frame()
                    pos, img, tilt = common.sheared_cell_frame(block["position"][j], block["image"][j], L,
                                                               block["le_offset"][j], origin_shift=0.5 * L)
                    box = np.array([L, L, 0.0, tilt / L, 0.0, 0.0], dtype=np.float32)
                    frame.configuration.step = int(block["step"][j])
                    frame.configuration.dimensions = 2
                    frame.configuration.box = box
                    frame.particles.N = n
                    frame.particles.types = ["A"]
                    frame.particles.typeid = np.zeros(n, dtype=np.uint32)
                    frame.particles.diameter = diameter
                    xyz = np.zeros((n, 3), dtype=np.float32)
                    xyz[:, :2] = pos
                    frame.particles.position = inside_float32(xyz, box)
                    ixyz = np.zeros((n, 3), dtype=np.int32)
                    if np.abs(img).max(initial=0) >= 2**31:
                        raise InputError(f"frame {start + j}: an image count does not fit GSD's int32")
                    ixyz[:, :2] = img
                    frame.particles.image = ixyz
                    frame.log = {f"polyshear/{name}": np.array([block[name][j]], dtype=np.float64)
                                 for name in ("strain", "time", "le_offset")}
                    if start + j == 0:
                        text = json.dumps(record, sort_keys=True).encode()
                        frame.log["polyshear/provenance"] = np.frombuffer(text, dtype=np.uint8)
                    traj.append(frame)
    return path
