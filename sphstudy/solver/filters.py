"""Density re-initialisation: an optional filter that the paper leaves open.

The Shepard filter (Colagrossi and Landrini 2003; Panizzo 2004) replaces every FLUID particle's
density, every few steps, by the zeroth-order corrected kernel average of its neighbours' densities:

    rho_a = sum_b m_b W_ab / sum_b (m_b / rho_b) W_ab     (b over all live particles, a included).

It conserves a uniform density exactly and damps particle-to-particle density noise, the noise that
drives disorder through the pressure term.  Measured in the cylinder case (D/dx 20, Re 60, t* = 8):
with pure Eq. (1) the particle number density upstream of the body rose 13 % while Eq. (1)'s density
fell 0.6 %, fluid pairs merged (0.01 dx) and Cd swung between 1.4 and 2.3; with the filter the
number density stayed within 1 % of the lattice's and the largest density error halved.
``density_filter: none`` keeps the paper's pure Eq. (1).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import SIGMA, shape
from .step import MASS, RHO, VOL, X, Y

FLUID = 0
FILTERS = ("none", "shepard")


@nb.njit(cache=True, parallel=True)
def shepard_density(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                    support, order, rho_out):
    """Shepard-filtered density of every FLUID particle, written to ``rho_out`` in particle order
    (Colagrossi and Landrini 2003).  ``fields``/``skind`` are the cell-ordered arrays of gather_sorted."""
    n = fields.shape[0]
    nx, ny = ncell[0], ncell[1]
    lx, ly = box_len[0], box_len[1]
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    support2 = support * support
    for a in nb.prange(n):
        if skind[a] != FLUID:
            continue
        xa = fields[a, X]
        ya = fields[a, Y]
        c = cell_sorted[a]
        cy = c // nx
        cx = c - cy * nx
        num = 0.0
        den = 0.0
        for oy in range(-reach, reach + 1):
            jy = cy + oy
            sy = 0.0
            if jy < 0 or jy >= ny:
                if not periodic[1]:
                    continue
                sy = -ly if jy < 0 else ly
                jy = jy + ny if jy < 0 else jy - ny
            for ox in range(-reach, reach + 1):
                jx = cx + ox
                sx = 0.0
                if jx < 0 or jx >= nx:
                    if not periodic[0]:
                        continue
                    sx = -lx if jx < 0 else lx
                    jx = jx + nx if jx < 0 else jx - nx
                cell = jy * nx + jx
                for b in range(cell_start[cell], cell_start[cell + 1]):
                    rx = xa - (fields[b, X] + sx)
                    ry = ya - (fields[b, Y] + sy)
                    r2 = rx * rx + ry * ry
                    if r2 >= support2:
                        continue
                    w = sigma * shape(kernel_code, np.sqrt(r2) * inv_h)[0]
                    num += fields[b, MASS] * w
                    den += fields[b, VOL] * w
        rho_out[order[a]] = num / den if den > 0.0 else fields[a, RHO]
