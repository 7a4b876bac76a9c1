"""The product with the contact adjacency, shared by the Jacobi and two-level CG.

A = D - adjacency (`polyshear.solve.assembly`); the CG variants form A p as D p (fused
into their vector passes) followed by `subtract_adjacency`.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def subtract_adjacency(contact_i, contact_j, v, out):
    """out -= (contact adjacency) v for (N, 2) arrays, contacts in order.

    Rows (x, y) as complex numbers: one 16-byte access each, the same bits, faster (the
    layouts measured against it: docs/performance.md, "Preconditioners").
    """
    vc = v.reshape(v.size).view(np.complex128)
    outc = out.reshape(out.size).view(np.complex128)
    for c in range(contact_i.shape[0]):
        i = contact_i[c]
        j = contact_j[c]
        outc[i] -= vc[j]
        outc[j] -= vc[i]
