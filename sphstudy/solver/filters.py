"""Density re-initialisation: an optional filter that the paper leaves open.

Every few steps each FLUID particle's density from Eq. (1) is replaced by a kernel sum over its
neighbours (b over all live particles, a included):

    summation:  rho_a = sum_b m_b W_ab                                  (Monaghan 1992)
    shepard:    rho_a = sum_b m_b W_ab / sum_b (m_b / rho_b) W_ab       (Colagrossi and Landrini 2003)

The continuity equation lets the density and the particle positions drift apart; with open
boundaries nothing pulls them back, and the count of fluid particles drifts (measured in the
cylinder case, see config.Numerics.density_filter).  The summation value ties the density to the
positions, so a pile-up or a rarefaction of particles raises or lowers the pressure; it needs a
full kernel support, which the cylinder scene gives every fluid particle (body layers, buffers
and periodic sides cover the support).  Shepard's normalised average only smooths the noise and
keeps the mean density of Eq. (1), drift included.
"""
from __future__ import annotations

import math

import numba as nb

from .cells import MASS, RHO, VOL, X, Y, grid_neighbour
from .kernels import SIGMA, shape

FLUID, BOUNDARY = 0, 1
FILTERS = ("none", "shepard", "summation")


def kernel_sum_density_row(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                           kernel_code, h, support, order, rho_out, normalise, target_kind, source_kind):
    """One cell-ordered particle a of ``kernel_sum_density`` (its docstring gives the rule), with the grid as
    scalars: written once as plain Python, compiled for the CPU (``nb.njit``) and for the GPU
    (``cuda.jit(device=True)``, sphstudy.solver.cuda.sph)."""
    if skind[a] != target_kind:
        return
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    c = cell_sorted[a]
    num = 0.0
    den = 0.0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                if source_kind >= 0 and skind[b] != source_kind:
                    continue
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2:
                    continue
                w = sigma * shape(kernel_code, math.sqrt(r2) * inv_h)[0]
                num += fields[b, MASS] * w
                den += fields[b, VOL] * w
    if normalise:
        rho_out[order[a]] = num / den if den > 0.0 else fields[a, RHO]
    else:
        rho_out[order[a]] = num


_kernel_sum_density_row_cpu = nb.njit(cache=True)(kernel_sum_density_row)


@nb.njit(cache=True, parallel=True)
def kernel_sum_density_by_rows(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                               support, order, rho_out, normalise=True, target_kind=FLUID, source_kind=-1):
    """``kernel_sum_density_row`` for every ``target_kind`` particle on the CPU, one call per particle as the CUDA
    engine runs it: the reference that the numba engine's walk (sphstudy.solver.numba.density_pass) is tested
    against.  The rule: the density from a kernel sum over the neighbours of ``source_kind`` (-1: every live
    kind, the particle itself included), the Shepard-normalised average sum_b m_b W_ab / sum_b V_b W_ab (Colagrossi
    and Landrini 2003) with ``normalise``, else the plain summation sum_b m_b W_ab (Monaghan 1992)."""
    n = fields.shape[0]
    for a in nb.prange(n):
        if skind[a] == target_kind:  # as well as in the row: most rows of a boundary average are not targets
            _kernel_sum_density_row_cpu(a, fields, skind, cell_start, cell_sorted, ncell[0], ncell[1], reach,
                                        periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h, support,
                                        order, rho_out, normalise, target_kind, source_kind)


#: how BOUNDARY particles get their density: "continuity" integrates Eq. (1) on the fixed particles (the paper,
#: Section 2.4.1); "fluid_average" sets it each step to the Shepard average of the neighbouring fluid densities
#: (the extrapolated wall pressure of Adami et al. 2012, without the acceleration term: the body is fixed and there
#: is no gravity).  Why: integrated by Eq. (1), a fixed particle sees fluid on one side only, so the one-sided sum
#: rho_b sum_f V_f v_bf . grad W does not vanish where the flow accelerates along the wall, and nothing pulls the
#: density back (measured at D/dx 12, Re 60: the body's outer ring at the shoulders drifted to rho - rho0 = -0.04
#: by t* 11, eight times the physical -0.005, and fluid crowded into the gap).
BODY_DENSITY = ("continuity", "fluid_average")
