"""The contact model's velocity solve: one sparse SPD system per step, three preconditioned CGs.

    assembly      the system A w = rhs (A = D - adjacency) in the force pass; pair buffers
    adjacency     the product with the adjacency, shared by the Jacobi and two-level CG
    jacobi        CG under Jacobi
    two_level     CG under Jacobi plus a coarse correction over square blocks
    gauss_seidel  CG under symmetric Gauss–Seidel (the default)
    workspace     the named settings and scratch the kernels share
    dispatch      assemble, warm-start and pick the variant (the step loop's entry)

What each costs and why it is the way it is: docs/performance.md.
"""

from polyshear.solve.assembly import Model, PairBuffers, contact_system, pair_buffers
from polyshear.solve.dispatch import contact_velocities, solve_contacts, solve_system
from polyshear.solve.gauss_seidel import solve_gauss_seidel
from polyshear.solve.jacobi import solve_jacobi
from polyshear.solve.two_level import solve_two_level
from polyshear.solve.workspace import PRECONDITIONERS, Settings, Workspace, settings, workspace

__all__ = ["Model", "PairBuffers", "PRECONDITIONERS", "Settings", "Workspace", "contact_system", "contact_velocities",
           "pair_buffers", "settings", "solve_contacts", "solve_gauss_seidel", "solve_jacobi", "solve_system",
           "solve_two_level", "workspace"]
