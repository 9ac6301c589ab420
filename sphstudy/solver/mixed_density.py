"""The summation density with a smoothing length per particle, for the settled coarse particles of a refined run
(``refinement.reinit_every``; sphstudy.solver.refinement's docstring gives the rule and why)."""
from __future__ import annotations

import functools
import math

import numba as nb

from .cells import MASS, X, Y, grid_neighbour
from .kernels import SIGMA, shape


@nb.njit(cache=True, parallel=True)
def mixed_summation_density(fields, skind, cell_start, cell_sorted, ncell, sreach, periodic, box_len, kernel_code, sh,
                            kappa, target, order, rho_out):
    """rho_a = sum_b m_b W(r_ab, h_ab), h_ab = (h_a + h_b) / 2, over every live neighbour b (a included; Monaghan
    1992) for each cell-ordered particle a with ``target[a]``, written to ``rho_out[order[a]]``: the summation
    density with a smoothing length per particle (``sh`` and the cell reach ``sreach`` of
    sphstudy.solver.cells.sorted_smoothing; the pair's support kappa h_ab)."""
    nx, ny = ncell[0], ncell[1]
    for a in nb.prange(fields.shape[0]):
        if not target[a]:
            continue
        xa = fields[a, X]
        ya = fields[a, Y]
        ha = sh[a]
        c = cell_sorted[a]
        reach = sreach[a]
        total = 0.0
        for oy in range(-reach, reach + 1):
            for ox in range(-reach, reach + 1):
                cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, box_len[0], box_len[1], periodic[0],
                                                      periodic[1])
                if not usable:
                    continue
                for b in range(cell_start[cell], cell_start[cell + 1]):
                    rx = xa - (fields[b, X] + sx)
                    ry = ya - (fields[b, Y] + sy)
                    hab = 0.5 * (ha + sh[b])
                    r = math.sqrt(rx * rx + ry * ry)
                    if r >= kappa * hab:
                        continue
                    total += fields[b, MASS] * SIGMA[kernel_code, 1] / (hab * hab) * shape(kernel_code, r / hab)[0]
        rho_out[order[a]] = total


@functools.cache
def lattice_kernel_sum(kernel_code: int, alpha: float, kappa: float) -> float:
    """sum_b V_b W_ab over a perfect square lattice at h = alpha dx (support kappa h): the summation density of
    such a lattice in rho0, which differs from 1 by the kernel's discrete sum (1.00009 for the quintic spline at
    alpha 1.1, 1.0105 for Wendland at 1.3), so that ``mixed_summation_density`` over it divided by this is rho0."""
    reach = int(math.ceil(kappa * alpha))
    total = 0.0
    for i in range(-reach, reach + 1):
        for j in range(-reach, reach + 1):
            q = math.hypot(i, j) / alpha
            if q < kappa:
                total += SIGMA[kernel_code, 1] / alpha**2 * shape(kernel_code, q)[0]
    return total
