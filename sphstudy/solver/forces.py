"""The part of the body's pressure force that a uniform pressure exerts through the particle sums.

The force on the body is the sum of m a over its particles (paper Section 2.4.1), with Eq. (2)'s
pressure term for a BOUNDARY particle b and its FLUID neighbours f:

    a_b = - sum_f m_f (P_b / rho_b^2 + P_f / rho_f^2) grad_b W_bf.

A uniform pressure exerts no net force on a closed body, but the discrete sum does not vanish
unless the fluid sits symmetrically around the body: Eq. (2) is not zeroth-order consistent
(Monaghan 2005).  With the background-pressure EOS, Eq. (5), every pressure carries P0 = beta Cs^2
rho0, 14 times the dynamic pressure rho0 U^2 / 2 at the paper's beta 0.07 and Cs 10 U, so a small
front-back asymmetry of the wall layer carries a large part of the pressure drag.
``uniform_pressure_accel`` evaluates that part: the same sum with both pressures replaced by the
rest pressure P(rho0).  The run records it beside Cd (series ``cd_pressure_uniform``) as a
diagnostic of the wall layer; it is not subtracted, because the total is what the fluid's momentum
balance gives (the pair terms are antisymmetric), and the motion is not changed.  Measured on the
base case at D/dx 12: -0.03 at t* 2-4, -0.77 at t* 20-30 with the paper's wall, within +-0.04 with
``body_density=fluid_average``.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .cells import MASS, RHO, X, Y, grid_neighbour
from .kernels import SIGMA, grad_factor

FLUID, BOUNDARY = 0, 1


def uniform_pressure_row(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                         kernel_code, h, support, order, p_rest, acc_out):
    """One cell-ordered particle a of ``uniform_pressure_accel`` (its docstring gives the rule), with the grid as
    scalars: written once as plain Python, compiled for the CPU (``nb.njit``) and for the GPU
    (``cuda.jit(device=True)``, sphstudy.solver.cuda.sph)."""
    if skind[a] != BOUNDARY:
        return
    inv_h = 1.0 / h
    norm_f = SIGMA[kernel_code, 1] * inv_h**4
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    inv_rho_a2 = 1.0 / (fields[a, RHO] * fields[a, RHO])
    c = cell_sorted[a]
    ax = 0.0
    ay = 0.0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                if skind[b] != FLUID:
                    continue
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2 or r2 == 0.0:
                    continue
                f_grad = norm_f * grad_factor(kernel_code, (r2**0.5) * inv_h)
                rho_b = fields[b, RHO]
                coef = fields[b, MASS] * p_rest * (inv_rho_a2 + 1.0 / (rho_b * rho_b)) * f_grad
                ax -= coef * rx
                ay -= coef * ry
    acc_out[order[a], 0] = ax
    acc_out[order[a], 1] = ay


_uniform_pressure_row_cpu = nb.njit(cache=True)(uniform_pressure_row)


@nb.njit(cache=True)
def uniform_pressure_accel(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                           support, sh, sreach, order, p_rest, acc_out):
    """a0_b = - sum_f m_f p_rest (1 / rho_b^2 + 1 / rho_f^2) grad_b W_bf for every BOUNDARY particle b
    over its FLUID neighbours f, the neighbours that Eq. (2) gives a fixed particle (paper Eq. (2) with
    P = p_rest; kernel gradients of Eqs. (10)-(13)), written to ``acc_out`` in particle order.

    ``fields``/``skind`` are the cell-ordered arrays of gather_sorted; ``p_rest`` is the EOS pressure at
    rho0 (P0 for Eq. (5)).  Serial: only the body's few hundred particles do work.
    With per-particle smoothing lengths (``sh``, ``sreach``; empty: all ``h``) each sums with its own h.
    """
    kappa = support / h
    for a in range(fields.shape[0]):
        # the kind test here as well as in the row: a call for every row would cost more than the sums
        if skind[a] == BOUNDARY:
            h_a = sh[a] if sh.shape[0] > 0 else h
            reach_a = sreach[a] if sh.shape[0] > 0 else reach
            support_a = kappa * h_a if sh.shape[0] > 0 else support
            _uniform_pressure_row_cpu(a, fields, skind, cell_start, cell_sorted, ncell[0], ncell[1], reach_a,
                                      periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h_a, support_a,
                                      order, p_rest, acc_out)


@nb.njit(cache=True)
def body_force_sums(body, kind, mass, acc_p, acc_v, acc_uniform, n):
    """(Fx_p, Fy_p, Fx_v, Fy_v, Fx_uniform, Fy_uniform): sum over the body's particles of m a for the
    pressure, viscous and rest-pressure parts (paper Section 2.4.1); one pass, no temporary arrays,
    because the interval-mean sampling asks for it every step.  A body particle is a BOUNDARY particle
    with the body flag: the flag alone could be that of a row reused by another kind."""
    out = np.zeros(6)
    for i in range(n):
        if body[i] and kind[i] == BOUNDARY:
            m = mass[i]
            out[0] += m * acc_p[i, 0]
            out[1] += m * acc_p[i, 1]
            out[2] += m * acc_v[i, 0]
            out[3] += m * acc_v[i, 1]
            out[4] += m * acc_uniform[i, 0]
            out[5] += m * acc_uniform[i, 1]
    return out
