"""The named structures the solve kernels share: the solver settings and the workspace.

``Settings``: preconditioner code (``PRECONDITIONERS``), relative tolerance, iteration cap,
whether to warm-start from the last step's w, and whether Jacobi preconditions at all
(``False``, plain CG, only to measure what it buys; Jacobi solve only).

``Workspace``: the system's right-hand side (N, 2), diagonal D and its inverse (N,), the
CG vectors residual, direction, product and preconditioned (N, 2), and the scratch of
the two-level (`CoarseSpace`) and Gauss–Seidel (`GaussSeidelSpace`) preconditioners,
empty unless that preconditioner is chosen. Allocated once per integrator: a step
allocates nothing.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from polyshear.solve.gauss_seidel import gauss_seidel_space
from polyshear.solve.two_level import coarse_space

JACOBI, TWO_LEVEL, GAUSS_SEIDEL = 0, 1, 2
PRECONDITIONERS = {"jacobi": JACOBI, "two-level": TWO_LEVEL, "gauss-seidel": GAUSS_SEIDEL}

Settings = namedtuple("Settings", "preconditioner tol max_iter warm_start jacobi")
Workspace = namedtuple("Workspace", "rhs diag inverse residual direction product preconditioned coarse gauss_seidel")
Settings.__doc__ = """Solver settings (see the module docstring).

Parameters
----------
preconditioner : int
    A code of `PRECONDITIONERS`.
tol : float
    Relative tolerance.
max_iter : int
    Iteration cap.
warm_start : bool
    Start from the last step's w.
jacobi : bool
    Jacobi solve only: False for plain CG.
"""
Workspace.__doc__ = """The system and scratch of the solve (see the module docstring).

Parameters
----------
rhs : numpy.ndarray
    Right-hand side (N, 2).
diag, inverse : numpy.ndarray
    D and 1/D (N,).
residual, direction, product, preconditioned : numpy.ndarray
    CG vectors (N, 2).
coarse : CoarseSpace
    Two-level scratch (empty unless chosen).
gauss_seidel : GaussSeidelSpace
    Gauss–Seidel scratch (empty unless chosen).
"""


def settings(preconditioner: str, tol: float, max_iter: int, *, warm_start: bool = True,
             jacobi: bool = True) -> Settings:
    """`Settings` for a preconditioner named as in `polyshear.spec.PRECONDITIONERS`.

    Parameters
    ----------
    preconditioner : str
        ``"jacobi"``, ``"two-level"`` or ``"gauss-seidel"``.
    tol : float
        Relative residual at which CG stops.
    max_iter : int
        Iteration cap.
    warm_start : bool
        Start from the last step's w.
    jacobi : bool
        Jacobi solve only: False for plain CG.

    Returns
    -------
    Settings
    """
    return Settings(PRECONDITIONERS[preconditioner], float(tol), int(max_iter), bool(warm_start), bool(jacobi))


def workspace(preconditioner: str, n: int, box_length: float) -> Workspace:
    """A `Workspace` for n disks in a box of side L under this preconditioner.

    Parameters
    ----------
    preconditioner : str
        A name of `PRECONDITIONERS`.
    n : int
        Number of disks.
    box_length : float
        Box side L.

    Returns
    -------
    Workspace
    """
    vectors = [np.zeros((n, 2)) for _ in range(5)]
    return Workspace(vectors[0], np.zeros(n), np.zeros(n), *vectors[1:],
                     coarse_space(n if preconditioner == "two-level" else 0, box_length),
                     gauss_seidel_space(n if preconditioner == "gauss-seidel" else 0))
