"""``regularisation=tvf``: the transport-velocity formulation of Adami, Hu & Adams (2013, J. Comput. Phys. 241).

The particles advect with a transport velocity u~ = u + du~ instead of u.  Over a kick-drift-kick step the
correction is driven by a constant background pressure p_b (Adami et al. 2013, Eqs. (13) and (16)),

    du~_a = (dt / 2) a~_a,   a~_a = -(p_b / m_a) sum_b (V_a^2 + V_b^2) grad_a W_ab,

so the particle moves by delta r_a = dt du~_a more than the flow moves it: down the gradient of the particle
concentration, which keeps the arrangement near-isotropic where the flow stretches it.  Because the particle
no longer moves with the fluid, the momentum equation carries the divergence of the extra stress
A = rho u (x) (u~ - u) (Adami et al. 2013, Eqs. (7) and (9)),

    (du/dt)_a += (1 / m_a) sum_b (V_a^2 + V_b^2) (A_a + A_b) / 2 . grad_a W_ab,

a pair-antisymmetric form, so momentum stays conserved between FLUID and BOUNDARY particles.  The density stays
with the particle (Adami et al. sum it from the positions; here the continuity equation carries it).  Making the
continuity follow the transport velocity as well (delta rho_a = rho_a sum_b V_b (delta r_a - delta r_b) .
grad_a W_ab, after the generalised TVF of Zhang, Hu & Adams 2017) was measured unstable: a jittered lattice at
rest (0.2 dx) began to move and grew to |u| = 0.25 Cs in 400 steps at p_b = rho0 Cs^2 (2 Cs at 4 rho0 Cs^2),
since the pressure that the displacement's divergence makes pulls the particles back into the clumps it opens;
without it the same lattice orders itself (the spread of sum_b V_b W_ab falls 0.040 -> 0.0005) and stays at rest.
The rest pressure of the equation of state still enters the momentum: the modern bundle sets beta = 0, where p_b
is the only background pressure.

Next to the buffers the rules of the shift hold (sphstudy.solver.shifting.delta_plus_shift_row): a correction
upstream is dropped beside an INFLOW particle, one downstream beside an OUTFLOW particle; |delta r_a| is
capped at ``cap`` (shift_cap h), a safety limit of ours.  The wall particles fill the support, so the
concentration gradient keeps fluid off a wall without a rule of its own.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .cells import MASS, RHO, VOL, VX, VY, X, Y, grid_neighbour
from .kernels import SIGMA, shape

FLUID, BOUNDARY, INFLOW, OUTFLOW = 0, 1, 2, 3


def _grad_factor(kernel_code, r2, inv_h, norm_f):
    """(1/r) dW/dr at r^2 > 0: grad_a W_ab = factor (x_a - x_b)."""
    q = math.sqrt(r2) * inv_h
    _f, d1, _d2 = shape(kernel_code, q)
    return norm_f * d1 / q


_grad_factor_cpu = nb.njit(cache=True, error_model="numpy")(_grad_factor)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def tvf_displacement(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h, support,
                     order, coef, cap, out_shift):
    """delta r_a = -(coef / m_a) sum_b (V_a^2 + V_b^2) grad_a W_ab for every FLUID particle a, coef = p_b dt^2 / 2
    (Adami, Hu & Adams 2013, Eq. (13) over one kick-drift-kick step), with the buffer rules and the cap of the
    module's docstring; written to ``out_shift`` in particle order (cell-ordered inputs of gather_sorted)."""
    nx, ny = ncell[0], ncell[1]
    inv_h = 1.0 / h
    norm_f = SIGMA[kernel_code, 1] * inv_h ** 4
    support2 = support * support
    for a in nb.prange(fields.shape[0]):
        if skind[a] != FLUID:
            continue
        xa = fields[a, X]
        ya = fields[a, Y]
        vol_a2 = fields[a, VOL] * fields[a, VOL]
        sum_x = 0.0
        sum_y = 0.0
        near_in = False
        near_out = False
        c = cell_sorted[a]
        for oy in range(-reach, reach + 1):
            for ox in range(-reach, reach + 1):
                cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, box_len[0], box_len[1], periodic[0],
                                                      periodic[1])
                if not usable:
                    continue
                for b in range(cell_start[cell], cell_start[cell + 1]):
                    rx = xa - (fields[b, X] + sx)
                    ry = ya - (fields[b, Y] + sy)
                    r2 = rx * rx + ry * ry
                    if r2 >= support2 or r2 == 0.0:
                        continue
                    if skind[b] == INFLOW:
                        near_in = True
                    elif skind[b] == OUTFLOW:
                        near_out = True
                    weight = (vol_a2 + fields[b, VOL] * fields[b, VOL]) * _grad_factor_cpu(kernel_code, r2, inv_h,
                                                                                             norm_f)
                    sum_x += weight * rx
                    sum_y += weight * ry
        dx = -coef * sum_x / fields[a, MASS]
        dy = -coef * sum_y / fields[a, MASS]
        if near_in and dx < 0.0:
            dx = 0.0
        if near_out and dx > 0.0:
            dx = 0.0
        size = math.sqrt(dx * dx + dy * dy)
        if size > cap:
            dx *= cap / size
            dy *= cap / size
        i = order[a]
        out_shift[i, 0] = dx
        out_shift[i, 1] = dy


@nb.njit(cache=True, parallel=True, error_model="numpy")
def tvf_stress_accel(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                     support, order, shift_sorted, inv_dt, out_acc):
    """For every FLUID and BOUNDARY particle a, from the displacements delta r (``shift_sorted``, cell order; zero
    off the fluid), the acceleration of the extra stress A = rho u (x) du~, du~ = delta r / dt,
    (1 / m_a) sum_b (V_a^2 + V_b^2) (A_a + A_b) / 2 . grad_a W_ab (Adami, Hu & Adams 2013, Eq. (7)), written to
    ``out_acc`` in particle order."""
    nx, ny = ncell[0], ncell[1]
    inv_h = 1.0 / h
    norm_f = SIGMA[kernel_code, 1] * inv_h ** 4
    support2 = support * support
    for a in nb.prange(fields.shape[0]):
        kind_a = skind[a]
        if kind_a != FLUID and kind_a != BOUNDARY:
            continue
        xa = fields[a, X]
        ya = fields[a, Y]
        vol_a2 = fields[a, VOL] * fields[a, VOL]
        dxa = shift_sorted[a, 0]
        dya = shift_sorted[a, 1]
        # A_a = rho_a u_a (x) du~_a, row i = velocity component, column j = transport component
        ra = fields[a, RHO] * inv_dt
        a00 = ra * fields[a, VX] * dxa
        a01 = ra * fields[a, VX] * dya
        a10 = ra * fields[a, VY] * dxa
        a11 = ra * fields[a, VY] * dya
        acc_x = 0.0
        acc_y = 0.0
        c = cell_sorted[a]
        for oy in range(-reach, reach + 1):
            for ox in range(-reach, reach + 1):
                cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, box_len[0], box_len[1], periodic[0],
                                                      periodic[1])
                if not usable:
                    continue
                for b in range(cell_start[cell], cell_start[cell + 1]):
                    rx = xa - (fields[b, X] + sx)
                    ry = ya - (fields[b, Y] + sy)
                    r2 = rx * rx + ry * ry
                    if r2 >= support2 or r2 == 0.0:
                        continue
                    factor = _grad_factor_cpu(kernel_code, r2, inv_h, norm_f)
                    gx = factor * rx
                    gy = factor * ry
                    dxb = shift_sorted[b, 0]
                    dyb = shift_sorted[b, 1]
                    vol_b = fields[b, VOL]
                    rb = fields[b, RHO] * inv_dt
                    b00 = rb * fields[b, VX] * dxb
                    b01 = rb * fields[b, VX] * dyb
                    b10 = rb * fields[b, VY] * dxb
                    b11 = rb * fields[b, VY] * dyb
                    w = 0.5 * (vol_a2 + vol_b * vol_b)
                    acc_x += w * ((a00 + b00) * gx + (a01 + b01) * gy)
                    acc_y += w * ((a10 + b10) * gx + (a11 + b11) * gy)
        i = order[a]
        out_acc[i, 0] = acc_x / fields[a, MASS]
        out_acc[i, 1] = acc_y / fields[a, MASS]


def transport_step(solver, found) -> None:
    """``regularisation=tvf`` at the end of a kick-drift-kick drift (sphstudy.solver.numba.core.Solver.regularise):
    move the FLUID particles by the transport correction and keep the extra stress's acceleration (``tvf_acc``)
    for the right-hand side at the new positions.  ``found`` is Solver._shift_pass's tuple."""
    from .cells import CELL_REACH
    from .shifting import apply_shift

    s, p = solver.settings, solver.p
    _fluid, _coef, order, cell_start, cell_sorted, (fields, skind, _wall) = found
    grid = (cell_start, cell_sorted, solver._ncell, CELL_REACH, solver._periodic, solver._len, solver.codes[0], s.h,
            s.support, order)
    p_b = s.tvf_pb * s.rho0 * s.cs * s.cs
    shift = solver._shift
    shift[: p.n] = 0.0
    tvf_displacement(fields, skind, *grid, 0.5 * p_b * solver.dt * solver.dt, s.shift_cap * s.h, shift)
    solver.tvf_acc[: p.n] = 0.0
    tvf_stress_accel(fields, skind, *grid, np.ascontiguousarray(shift[order]), 1.0 / solver.dt, solver.tvf_acc)
    apply_shift(p.pos, p.kind, p.n, shift, solver._lo, solver._len, solver._periodic)
