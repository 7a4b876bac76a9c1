"""Lees–Edwards geometry of the square box: offset, minimum image, wrapping, unwrapping.

Conventions (the trajectory files and every kernel use them):

- Positions are wrapped into [0, L)² and the imposed flow is u(y) = γ̇ y x̂ with y
  measured from the bottom of the box.
- The periodic image above the box (y + L) is displaced in x by the reduced offset
  s = L·(γ mod 1) ∈ [0, L); γ, the total strain, is kept separately so that a long
  run loses no precision in s.
- Each particle carries integer image counts (n_x, n_y) such that its unwrapped
  (continuous) position is  u = (x + n_x L + n_y s,  y + n_y L).
  When γ crosses an integer, s drops by L and n_x += n_y keeps u unchanged.

Scalar helpers are Numba functions so kernels can inline them; they also run from
Python. Arrays: positions (N, 2) float64, images (N, 2) int64.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def offset(strain: float, box_length: float) -> float:
    """Reduced Lees–Edwards offset s = L·(γ mod 1) ∈ [0, L)."""
    s = box_length * (strain - math.floor(strain))
    return s if s < box_length else 0.0


@numba.njit(cache=True, inline="always")
def minimum_image(dx, dy, box_length, shift):
    """Nearest-image separation (dx, dy) under Lees–Edwards with reduced offset ``shift``."""
    ny = math.floor(dy / box_length + 0.5)
    dy -= ny * box_length
    dx -= ny * shift
    dx -= math.floor(dx / box_length + 0.5) * box_length
    return dx, dy


@numba.njit(cache=True, inline="always")
def wrap_one(x, y, n_x, n_y, box_length, shift):
    """One particle of `wrap`: (x, y, n_x, n_y) mapped into [0, L)² (for kernels that fuse it)."""
    # loop until inside: y = -1e-300 + L rounds to L and needs a second pass
    while not (0.0 <= y < box_length):
        if y >= box_length:
            y -= box_length
            x -= shift
            n_y += 1
        else:
            y += box_length
            x += shift
            n_y -= 1
    while not (0.0 <= x < box_length):
        if x >= box_length:
            x -= box_length
            n_x += 1
        else:
            x += box_length
            n_x -= 1
    return x, y, n_x, n_y


@numba.njit(cache=True)
def wrap(positions, images, box_length, shift):
    """Map positions back into [0, L)² in place, updating the image counts."""
    for i in range(positions.shape[0]):
        x, y, n_x, n_y = wrap_one(positions[i, 0], positions[i, 1], images[i, 0], images[i, 1], box_length, shift)
        positions[i, 0], positions[i, 1] = x, y
        images[i, 0], images[i, 1] = n_x, n_y


def advance_strain(images: np.ndarray, old_strain: float, new_strain: float) -> None:
    """Keep unwrapped positions fixed when s wraps: n_x += n_y per integer of γ crossed."""
    crossed = math.floor(new_strain) - math.floor(old_strain)
    if crossed:
        images[:, 0] += crossed * images[:, 1]


def unwrap(positions: np.ndarray, images: np.ndarray, box_length: float, shift: float) -> np.ndarray:
    """Continuous positions u = (x + n_x L + n_y s, y + n_y L); works on (..., N, 2) arrays."""
    positions = np.asarray(positions, dtype=float)
    images = np.asarray(images)
    shift = np.asarray(shift, dtype=float)[..., None]
    out = positions.copy()
    out[..., 0] += images[..., 0] * box_length + images[..., 1] * shift
    out[..., 1] += images[..., 1] * box_length
    return out
