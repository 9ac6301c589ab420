"""The wall of Adami, Hu & Adams (2012): the state of the fixed wall particles from the fluid beside them.

Adami, S., Hu, X. Y., Adams, N. A. (2012), A generalized wall boundary condition for smoothed particle
hydrodynamics, J. Comput. Phys. 231, 7057-7075.  Each step, before the pair sums, every BOUNDARY
particle w takes

    p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f x_wf W_wf] / sum_f W_wf          (their Eq. (27))
    rho_w = EOS^-1(p_w)                                                             (their Eq. (28))
    u~_w = 2 u_w - sum_f u_f W_wf / sum_f W_wf                                      (their Eqs. (22)-(23))

over its fluid-phase neighbours f (FLUID, INFLOW, OUTFLOW), x_wf = x_w - x_f.  The pressure and density
enter the momentum and continuity sums as those of any particle; u~_w enters the viscous term only.
Unlike the paper's wall, whose density integrates Eq. (1) and so remembers every change of how much
of its kernel the fluid covers, this wall has no memory: it follows the fluid's pressure each step.
"""
from __future__ import annotations

import numba as nb

from .cells import MASS, P_RHO2, RHO, VOL, VX, VY, X, Y, grid_neighbour
from .kernels import SIGMA, shape
from .physics import pressure

FLUID, BOUNDARY, INFLOW, OUTFLOW = 0, 1, 2, 3


@nb.njit(cache=True, error_model="numpy")
def inverse_pressure(eos_code, p, rho0, cs, p0):
    """Density of pressure p: the inverse of paper Eqs. (3)-(5) (sphstudy.solver.physics.pressure)."""
    if eos_code == 0:
        return p / (cs * cs)
    elif eos_code == 1:
        return rho0 + p / (cs * cs)
    return rho0 + (p - p0) / (cs * cs)


def adami_wall_row(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                   kernel_code, h, support, eos_code, rho0, cs, p0, accel_x, accel_y, order, rho_out):
    """One cell-ordered particle a of ``adami_wall_state`` (its docstring gives the rule), with the grid as
    scalars: written once as plain Python, compiled for the CPU (``nb.njit``) and for the GPU
    (``cuda.jit(device=True)``, sphstudy.solver.cuda.sph)."""
    if skind[a] != BOUNDARY:
        return
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    c = cell_sorted[a]
    sum_w = 0.0
    sum_pw = 0.0
    sum_rx = 0.0
    sum_ry = 0.0
    sum_ux = 0.0
    sum_uy = 0.0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                if skind[b] == BOUNDARY:
                    continue
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2:
                    continue
                w = sigma * shape(kernel_code, r2**0.5 * inv_h)[0]
                rho_b = fields[b, RHO]
                sum_w += w
                sum_pw += fields[b, P_RHO2] * rho_b * rho_b * w
                sum_rx += rho_b * rx * w
                sum_ry += rho_b * ry * w
                sum_ux += fields[b, VX] * w
                sum_uy += fields[b, VY] * w
    if sum_w > 0.0:
        p_w = (sum_pw + accel_x * sum_rx + accel_y * sum_ry) / sum_w
        wall[a, 0] = 2.0 * fields[a, VX] - sum_ux / sum_w
        wall[a, 1] = 2.0 * fields[a, VY] - sum_uy / sum_w
    else:
        p_w = pressure(eos_code, rho0, rho0, cs, p0)
        wall[a, 0] = fields[a, VX]
        wall[a, 1] = fields[a, VY]
    rho_w = max(inverse_pressure(eos_code, p_w, rho0, cs, p0), 1e-3 * rho0)
    p_w = pressure(eos_code, rho_w, rho0, cs, p0)
    fields[a, RHO] = rho_w
    fields[a, P_RHO2] = p_w / (rho_w * rho_w)
    fields[a, VOL] = fields[a, MASS] / rho_w
    rho_out[order[a]] = rho_w


_adami_wall_row_cpu = nb.njit(cache=True)(adami_wall_row)


@nb.njit(cache=True, parallel=True)
def adami_wall_state(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                     support, sh, sreach, eos_code, rho0, cs, p0, accel_x, accel_y, order, rho_out):
    """Set the wall state of Adami et al. (2012), Eqs. (22), (23), (27), (28), on every BOUNDARY row.

    ``fields``/``skind``/``wall`` are the cell-ordered arrays of gather_sorted: the density, P / rho^2 and
    volume columns of the BOUNDARY rows are replaced by the extrapolated values, and ``wall[:, 0:2]`` gets
    u~_w, the wall velocity of the viscous term (sphstudy.solver.numba.step.pair_sums with wall_code 1);
    ``rho_out`` (particle order) gets rho_w.  (accel_x, accel_y) is g - a_w: the body force on the fluid
    (the walls are fixed).  A wall particle with no fluid in its support takes rho0 and its own velocity.
    With per-particle smoothing lengths (``sh``, ``sreach`` of sphstudy.solver.cells.sorted_smoothing; empty: all
    ``h``) each wall particle averages over its own support, kappa h_w.
    """
    n = fields.shape[0]
    kappa = support / h
    for a in nb.prange(n):
        if skind[a] == BOUNDARY:  # as well as in the row: a call for every fluid row would cost more than the sums
            h_a = sh[a] if sh.shape[0] > 0 else h
            reach_a = sreach[a] if sh.shape[0] > 0 else reach
            support_a = kappa * h_a if sh.shape[0] > 0 else support
            _adami_wall_row_cpu(a, fields, skind, wall, cell_start, cell_sorted, ncell[0], ncell[1], reach_a,
                                periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h_a, support_a,
                                eos_code, rho0, cs, p0, accel_x, accel_y, order, rho_out)
