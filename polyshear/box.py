"""Lees–Edwards geometry of the square box: offset, minimum image, wrapping, unwrapping.

The one home of these formulas: everything else imports them from here.

Conventions (the trajectory files and every kernel use them):

- Positions are wrapped into [0, L)² and the imposed flow is u(y) = γ̇ y x̂ with y
  measured from the bottom of the box.
- The periodic image above the box (y + L) is displaced in x by the reduced offset
  s = L·(γ mod 1) ∈ [0, L); γ, the total strain, is kept separately so that a long
  run loses no precision in s.
- Each particle carries integer image counts (n_x, n_y) such that its unwrapped
  (continuous) position is  u = (x + n_x L + n_y s,  y + n_y L).
  When γ crosses an integer, s drops by L and n_x += n_y keeps u unchanged.

Three forms of each idea, the same bits wherever they overlap:

- scalar, plain Python: `offset`, `minimum_image` (the reference the others are checked
  against, tests/test_box.py);
- array, NumPy, broadcasting over leading dimensions: `offset_array`,
  `minimum_image_array`, `unwrap`, `wrap_unwrapped`;
- jitted, Numba, inlined into kernels: `offset_jit`, `minimum_image_jit`,
  `minimum_image_wrapped` (for differences of wrapped positions: selects instead of a
  floor in y, a multiplication instead of a division, so it vectorises; the same image
  except at exact ties |Δ| = L/2) and `minimum_image_wrapped_scalar` (the same with
  branches, for loops that do not vectorise), `wrap_one`, `wrap`.

Minimum image: y is folded first, then x in that row, which finds the nearest image
whenever one is shorter than L/2 (every cutoff is). A component of exactly half a box
is a tie between two rows or columns; the forms may pick either (both at least L/2 long).
Arrays: positions (..., N, 2) float64, images (..., N, 2) int64.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# --- the offset s = L (γ mod 1) ------------------------------------------------------


def offset(strain: float, box_length: float) -> float:
    """Reduced Lees–Edwards offset s = L·(γ mod 1) ∈ [0, L)."""
    s = box_length * (strain - math.floor(strain))
    return s if s < box_length else 0.0


@numba.njit(cache=True, inline="always")
def offset_jit(strain, box_length):
    """`offset` for kernels (the same formula, the same bits)."""
    s = box_length * (strain - math.floor(strain))
    return s if s < box_length else 0.0


def offset_array(strain, box_length: float) -> np.ndarray:
    """`offset` of every strain in an array (float64, the same bits)."""
    strain = np.asarray(strain, dtype=np.float64)
    s = box_length * (strain - np.floor(strain))
    return np.where(s < box_length, s, 0.0)


# --- minimum image -------------------------------------------------------------------


def minimum_image(dx: float, dy: float, box_length: float, shift: float) -> tuple[float, float]:
    """Nearest-image separation (dx, dy) under Lees–Edwards with reduced offset ``shift``."""
    ny = math.floor(dy / box_length + 0.5)
    dy -= ny * box_length
    dx -= ny * shift
    dx -= math.floor(dx / box_length + 0.5) * box_length
    return dx, dy


def minimum_image_array(d, box_length: float, shift) -> np.ndarray:
    """`minimum_image` of separations d (..., 2); ``shift`` broadcasts over the leading dims."""
    d = np.array(d, dtype=float)
    shift = np.asarray(shift, dtype=float)
    ny = np.floor(d[..., 1] / box_length + 0.5)
    d[..., 1] -= ny * box_length
    d[..., 0] -= ny * shift
    d[..., 0] -= np.floor(d[..., 0] / box_length + 0.5) * box_length
    return d


@numba.njit(cache=True, inline="always")
def minimum_image_jit(dx, dy, box_length, shift):
    """`minimum_image` for kernels (the same bits)."""
    ny = math.floor(dy / box_length + 0.5)
    dy -= ny * box_length
    dx -= ny * shift
    dx -= math.floor(dx / box_length + 0.5) * box_length
    return dx, dy


@numba.njit(cache=True, inline="always")
def minimum_image_wrapped(dx, dy, box_length, half, inverse, shift):
    """`minimum_image` of a difference of two wrapped positions (|dx|, |dy| < L).

    ``half`` = L/2 and ``inverse`` = 1/L are passed in (hoisted out of pair loops). Selects
    in y and a multiply in x keep a pair loop branch-free (SIMD); every subtraction of L
    here is exact (Sterbenz), so the result has the bits of `minimum_image` except at ties.
    """
    up = dy > half
    down = dy < -half
    dy = dy - box_length if up else (dy + box_length if down else dy)
    dx = dx - shift if up else (dx + shift if down else dx)
    dx -= box_length * np.floor(dx * inverse + 0.5)
    return dx, dy


@numba.njit(cache=True, inline="always")
def minimum_image_wrapped_scalar(dx, dy, box_length, half, shift):
    """`minimum_image_wrapped` for pair loops that do not vectorise: branches, which predict
    well there and cost less than the floor (the same bits; a tie keeps +L/2)."""
    if dy > half:
        dy -= box_length
        dx -= shift
    elif dy < -half:
        dy += box_length
        dx += shift
    while dx > half:
        dx -= box_length
    while dx < -half:
        dx += box_length
    return dx, dy


# --- wrapping and unwrapping -----------------------------------------------------------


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
    """Map positions (N, 2) back into [0, L)² in place, updating the image counts."""
    for i in range(positions.shape[0]):
        x, y, n_x, n_y = wrap_one(positions[i, 0], positions[i, 1], images[i, 0], images[i, 1], box_length, shift)
        positions[i, 0], positions[i, 1] = x, y
        images[i, 0], images[i, 1] = n_x, n_y


def advance_strain(images: np.ndarray, old_strain: float, new_strain: float) -> None:
    """Keep unwrapped positions fixed when s wraps: n_x += n_y per integer of γ crossed."""
    crossed = math.floor(new_strain) - math.floor(old_strain)
    if crossed:
        images[:, 0] += crossed * images[:, 1]


def unwrap(positions, images, box_length: float, shift) -> np.ndarray:
    """Continuous positions u = (x + n_x L + n_y s, y + n_y L) of (..., N, 2) arrays.

    ``shift`` has the leading shape (one offset per frame).
    """
    positions = np.asarray(positions, dtype=float)
    images = np.asarray(images)
    shift = np.asarray(shift, dtype=float)[..., None]
    x = positions[..., 0] + (images[..., 0] * box_length + images[..., 1] * shift)
    y = positions[..., 1] + images[..., 1] * box_length
    return np.stack([x, y], axis=-1)


def wrap_unwrapped(u, box_length: float, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """Wrapped positions in [0, L)² and images (n_x, n_y) with ``unwrap(...) == u`` for one frame (N, 2)."""
    u = np.asarray(u, dtype=float)
    L = box_length
    ny = np.floor(u[:, 1] / L)
    y = u[:, 1] - ny * L
    # rounding can leave a coordinate at exactly L: move it to the next image (before x,
    # which depends on the row)
    over_y = y >= L
    y[over_y] -= L
    ny[over_y] += 1
    xt = u[:, 0] - ny * shift
    nx = np.floor(xt / L)
    x = xt - nx * L
    over_x = x >= L
    x[over_x] -= L
    nx[over_x] += 1
    x[x < 0] = 0.0  # -0.0 or -1e-17 after subtraction: inside the box to rounding
    y[y < 0] = 0.0
    return np.stack([x, y], axis=1), np.stack([nx, ny], axis=1).astype(np.int64)
