"""Small schema-valid synthetic trajectories with a known nonaffine motion.

Disks are placed at random (not a packing: these trajectories test and demonstrate the
analyses, not the physics). Every frame interval k → k+1 moves each disk by the exact
affine shear of its current unwrapped position plus a prescribed nonaffine increment:

    u(k+1) = u(k) + Δγ_k · u_y(k) · x̂ + D_k,

so the nonaffine displacement of eq. 1 (window-start y) over one frame is exactly D_k.
Positions are then wrapped into the box with integer image counts for the Lees–Edwards
offset of each frame, at any strain (γ > 1 included). The file follows
``data_schema/trajectory.json``; its ``synthetic`` attribute says how it was made.

- `from_unwrapped(u, strain, radius, box_length, ...)`: any unwrapped motion → Dataset.
- `quadrupole_increments(pos, box_length, shift, sources, a2)`: the A₂ cos 2θ
  pattern of the paper (its sign convention) around chosen source disks.
- `synthetic_trajectory(...)`: the two together, plus Gaussian noise, for users.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from polyshear import box, schema, sizes
from polyshear.errors import InputError
from polyshear.spec import SimulationSpec
from polyshear.trajectory import global_attrs

# the generator's callers (tests, notebooks) wrap their own motions with it
wrap_unwrapped = box.wrap_unwrapped


def from_unwrapped(u: np.ndarray, strain: np.ndarray, radius: np.ndarray, box_length: float,
                   distribution: str = "exponential", alpha: float = 10.0,
                   strain_rate: float = 1e-4, description: str = "synthetic") -> xr.Dataset:
    """A trajectory Dataset from unwrapped positions u (F, N, 2) at strains (F,)."""
    u = np.asarray(u, dtype=float)
    strain = np.asarray(strain, dtype=float)
    n_frames, n = u.shape[:2]
    if n_frames < 2 or strain.shape != (n_frames,):
        raise InputError("a synthetic trajectory needs at least 2 frames and one strain per frame")
    spacing = np.diff(strain)
    record_every = float(np.median(spacing))
    if not np.allclose(spacing, record_every, rtol=1e-9, atol=1e-12) or record_every <= 0:
        raise InputError("synthetic frames must be equally spaced in increasing strain")
    L = float(box_length)
    shifts = box.offset_array(strain, L)
    pos = np.empty_like(u)
    img = np.empty(u.shape, dtype=np.int64)
    for k in range(n_frames):
        pos[k], img[k] = box.wrap_unwrapped(u[k], L, shifts[k])
    spec = SimulationSpec(distribution=distribution, alpha=float(alpha), n=int(n),
                          phi=float(min(0.99, np.pi * np.sum(radius**2) / L**2)),
                          strain_rate=strain_rate, strain=float(strain[-1]), record_every=record_every,
                          transient=float(strain[0]))
    attrs = global_attrs(spec, L)
    attrs.update(title=f"polyshear synthetic trajectory ({description})", synthetic=description)
    nothing = np.full(n_frames, np.nan)
    ds = schema.build(
        "trajectory",
        dict(strain=strain, time=strain / strain_rate,
             step=np.round(strain / (strain_rate * spec.dt_used)).astype(np.int64),
             le_offset=shifts, radius=np.asarray(radius, dtype=float), position=pos, image=img,
             potential_energy=nothing, shear_stress=nothing),
        coords=dict(frame=np.arange(n_frames, dtype=np.int64), particle=np.arange(n, dtype=np.int64),
                    spatial=np.array(["x", "y"])),
        attrs=attrs,
        extra_attrs={name: {"comment": "not computed: synthetic"} for name in ("potential_energy", "shear_stress")},
    )
    schema.validate(ds, "trajectory", source="synthetic trajectory")
    return ds


def integrate(u0: np.ndarray, strain: np.ndarray, increments: np.ndarray) -> np.ndarray:
    """Unwrapped positions (F, N, 2): affine shear of the current y plus increments (F−1, N, 2)."""
    u = np.empty((strain.size, *u0.shape))
    u[0] = u0
    for k in range(strain.size - 1):
        u[k + 1] = u[k] + increments[k]
        u[k + 1, :, 0] += (strain[k + 1] - strain[k]) * u[k, :, 1]
    return u


def quadrupole_increments(pos: np.ndarray, box_length: float, shift: float, sources, a2: float,
                          r_max: float = np.inf) -> np.ndarray:
    """Nonaffine increment (N, 2) of a radial field A₂ cos 2θ_p around each source disk.

    ``pos`` are wrapped positions and ``shift`` the Lees–Edwards offset of the frame.
    θ_p is the paper's angle: with θ the usual angle from x̂, θ_p = θ − π/4, so
    cos 2θ_p = sin 2θ = 2 x y / r². A₂ < 0 means outward motion along the compressive
    directions (upper-left, lower-right) and inward along the extensional ones. Disks
    within r_max of a source (minimum image) move by A₂ sin 2θ r̂; sources themselves
    do not move. Fields of several sources add.
    """
    out = np.zeros_like(pos, dtype=float)
    for i in np.atleast_1d(sources):
        d = box.minimum_image_array(pos - pos[i], box_length, shift)
        r = np.hypot(d[:, 0], d[:, 1])
        near = (r > 0) & (r < r_max)
        near[i] = False
        amp = a2 * 2.0 * d[near, 0] * d[near, 1] / r[near] ** 2
        out[near] += amp[:, None] * d[near] / r[near, None]
    return out


def synthetic_trajectory(n: int = 300, n_frames: int = 11, record_every: float = 0.005,
                         first_strain: float = 0.2, distribution: str = "exponential", alpha: float = 10.0,
                         phi: float = 0.93, a2: float = 0.0, n_sources: int = 1, noise: float = 0.0,
                         seed: int = 0) -> xr.Dataset:
    """Random disks under exact affine shear plus an A₂ pattern around the largest disks plus noise.

    ``a2`` is the amplitude per frame interval (units of <R>) of the radial field around
    each of the ``n_sources`` largest disks, recomputed from the current positions at
    every frame; ``noise`` the standard deviation of independent Gaussian increments.
    """
    rng = np.random.default_rng(seed)
    radius = sizes.sample(n, distribution, alpha, rng)
    L = float(math.sqrt(np.pi * np.sum(radius**2) / phi))
    strain = first_strain + record_every * np.arange(n_frames)
    sources = np.argsort(radius)[::-1][:n_sources] if a2 != 0.0 else np.array([], dtype=int)
    u = np.empty((n_frames, n, 2))
    u[0] = rng.random((n, 2)) * L
    for k in range(n_frames - 1):
        inc = noise * rng.standard_normal((n, 2))
        if sources.size:
            shift = box.offset(strain[k], L)
            inc += quadrupole_increments(box.wrap_unwrapped(u[k], L, shift)[0], L, shift, sources, a2)
        u[k + 1] = u[k] + inc
        u[k + 1, :, 0] += (strain[k + 1] - strain[k]) * u[k, :, 1]
    return from_unwrapped(u, strain, radius, L, distribution, alpha,
                          description=f"a2={a2:g} around {sources.size} largest, noise={noise:g}, seed={seed}")
