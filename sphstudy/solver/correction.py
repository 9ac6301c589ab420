"""The renormalised kernel gradient in the pressure and viscous terms (``numerics.kernel_correction=all``).

Bonet & Lok (1999), Comput. Methods Appl. Mech. Engrg. 180, 97-115 (their Section 4), and the kernel correction
matrix as SPHinXsys uses it (Zhang, Rezavand & Hu 2021): each FLUID particle a carries

    L_a = M_a^-1,   M_a = sum_b V_b (x_b - x_a) (x) grad_a W_ab,

over all its live neighbours, so that sum_b V_b (f_b - f_a) L_a grad_a W_ab is exact for a linear field f.  M is
the identity for a full, ordered support; it departs from it where the arrangement is stretched or clumped.
Other kinds keep L = I (a BOUNDARY row sums only the fluid beside it, so its force on the fluid must be the
fluid's on it).  The pair terms take the pair's mean L_ab = (L_a + L_b) / 2 in place of the identity,

    a_p = -sum_b m_b (P_a / rho_a^2 + P_b / rho_b^2) L_ab grad_a W_ab                 (paper Eq. (2), corrected)
    F_ab -> x_ab . (L_ab grad_a W_ab) / r_ab^2  in the viscous terms, paper Eqs. (6)-(9),

which keeps each pair's force antisymmetric: momentum is conserved as without the correction.  Continuity,
paper Eq. (1), keeps the plain gradient.  The pass overwrites acc_p and acc_v of ``pair_sums``
(sphstudy.solver.numba.step) with the same pair rules (walls, buffers), at the cost of two more neighbour walks.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .cells import MASS, P_RHO2, RHO, VOL, VX, VY, X, Y, grid_neighbour
from .kernels import SIGMA, grad_factor, shape
from .physics import viscous_pair, wall_pair_velocity

FLUID, BOUNDARY, INFLOW, OUTFLOW = 0, 1, 2, 3
#: the choices of numerics.kernel_correction
KERNEL_CORRECTIONS = ("none", "all")
#: det M below this keeps L = I: a support too empty or too flat for its moment matrix to be inverted safely
MIN_DET = 0.25


@nb.njit(cache=True)
def _matrix_row(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code, h,
                support, out):
    out[a, 0] = 1.0
    out[a, 1] = 0.0
    out[a, 2] = 1.0
    if skind[a] != FLUID:
        return
    inv_h = 1.0 / h
    norm_f = SIGMA[kernel_code, 1] * inv_h**4
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    c = cell_sorted[a]
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2 or r2 == 0.0:
                    continue
                coef = fields[b, VOL] * norm_f * grad_factor(kernel_code, r2**0.5 * inv_h)
                m00 -= coef * rx * rx
                m01 -= coef * rx * ry
                m11 -= coef * ry * ry
    det = m00 * m11 - m01 * m01
    if det > MIN_DET:
        out[a, 0] = m11 / det
        out[a, 1] = -m01 / det
        out[a, 2] = m00 / det


@nb.njit(cache=True, parallel=True)
def correction_matrices(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                        support, out):
    """L_a = M_a^-1 (Bonet & Lok 1999) of every cell-ordered particle into ``out[k] = (L_xx, L_xy, L_yy)``:
    FLUID rows from their neighbours, the other kinds the identity."""
    for a in nb.prange(fields.shape[0]):
        _matrix_row(a, fields, skind, cell_start, cell_sorted, ncell[0], ncell[1], reach, periodic[0], periodic[1],
                    box_len[0], box_len[1], kernel_code, h, support, out)


@nb.njit(cache=True, error_model="numpy")
def _corrected_row(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code,
                   visc_code, h, support, mu, beta_max, wall_code, lmat, order, acc_p, acc_v):
    kind_a = skind[a]
    i = order[a]
    if kind_a != FLUID and kind_a != BOUNDARY:
        return
    is_fluid_a = kind_a == FLUID
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] / (h * h)
    norm_f = sigma * inv_h * inv_h
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    vxa = fields[a, VX]
    vya = fields[a, VY]
    rho_a = fields[a, RHO]
    pa_term = fields[a, P_RHO2]
    mu_over_rho_a = mu / rho_a
    la0 = lmat[a, 0]
    la1 = lmat[a, 1]
    la2 = lmat[a, 2]
    c = cell_sorted[a]
    apx = 0.0
    apy = 0.0
    avx = 0.0
    avy = 0.0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                kind_b = skind[b]
                if not is_fluid_a and kind_b != FLUID:
                    continue
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2 or r2 == 0.0:
                    continue
                q = r2**0.5 * inv_h
                f_grad = norm_f * grad_factor(kernel_code, q)
                l0 = 0.5 * (la0 + lmat[b, 0])
                l1 = 0.5 * (la1 + lmat[b, 1])
                l2 = 0.5 * (la2 + lmat[b, 2])
                gx = f_grad * (l0 * rx + l1 * ry)
                gy = f_grad * (l1 * rx + l2 * ry)
                m_b = fields[b, MASS]
                pcoef = m_b * (pa_term + fields[b, P_RHO2])
                apx -= pcoef * gx
                apy -= pcoef * gy
                vx = vxa - fields[b, VX]
                vy = vya - fields[b, VY]
                if kind_b == BOUNDARY or not is_fluid_a:
                    w = np.int64(b) if is_fluid_a else np.int64(a)
                    vx, vy = wall_pair_velocity(wall_code, beta_max, is_fluid_a, wall[w, 0], wall[w, 1], wall[w, 2],
                                                vx, vy, rx, ry, vxa if is_fluid_a else fields[b, VX],
                                                vya if is_fluid_a else fields[b, VY])
                d2w = sigma * inv_h * inv_h * shape(kernel_code, q)[2] if visc_code >= 2 else 0.0
                dvx, dvy = viscous_pair(visc_code, 2, m_b, fields[b, VOL], rho_a, fields[b, RHO], mu, mu_over_rho_a,
                                        vx, vy, rx, ry, r2, (rx * gx + ry * gy) / r2, d2w)
                avx += dvx
                avy += dvy
    acc_p[i, 0] = apx
    acc_p[i, 1] = apy
    acc_v[i, 0] = avx
    acc_v[i, 1] = avy


@nb.njit(cache=True, parallel=True)
def corrected_pair_sums(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code,
                        visc_code, h, support, mu, beta_max, wall_code, lmat, order, acc_p, acc_v):
    """Paper Eq. (2) with the renormalised gradient L_ab grad_a W_ab (the module's docstring) for every FLUID and
    BOUNDARY particle, into acc_p and acc_v (particle order), the arguments as ``pair_sums``'s
    (sphstudy.solver.numba.step) and ``lmat`` from ``correction_matrices``."""
    for a in nb.prange(fields.shape[0]):
        _corrected_row(a, fields, skind, wall, cell_start, cell_sorted, ncell[0], ncell[1], reach, periodic[0],
                       periodic[1], box_len[0], box_len[1], kernel_code, visc_code, h, support, mu, beta_max,
                       wall_code, lmat, order, acc_p, acc_v)


def correct_accelerations(settings, sorted_fields, cell_start, cell_sorted, ncell, reach, periodic, box_len, codes,
                          wall_code, order, acc_p, acc_v) -> np.ndarray:
    """Overwrite acc_p and acc_v with the corrected pair terms (``corrected_pair_sums``) at the state of
    ``sorted_fields`` (gather_sorted's, with the wall rows already set); returns L in cell order."""
    fields, skind, wall = sorted_fields
    s = settings
    lmat = np.empty((fields.shape[0], 3))
    correction_matrices(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, codes[0], s.h,
                        s.support, lmat)
    corrected_pair_sums(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len, codes[0],
                        codes[1], s.h, s.support, s.mu, s.beta_max, wall_code, lmat, order, acc_p, acc_v)
    return lmat
