"""``regularisation=tvf``: the transport-velocity formulation of Adami, Hu & Adams (2013, J. Comput. Phys. 241).

The particles advect with a transport velocity u~ = u + du~ instead of u.  Over a kick-drift-kick step the
correction is driven by a constant background pressure p_b (Adami et al. 2013, their transport velocity),

    du~_a = (dt / 2) a~_a,   a~_a = -(p_b / m_a) sum_b (V_a^2 + V_b^2) grad_a W_ab,

so the particle moves by delta r_a = dt du~_a more than the flow moves it: down the gradient of the particle
concentration, which keeps the arrangement near-isotropic where the flow stretches it.  Because the particle
no longer moves with the fluid, the momentum equation carries the divergence of the extra stress
A = rho u (x) (u~ - u) (Adami et al. 2013, their momentum equation),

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

from ..cells import CELL_REACH, MASS, RHO, VOL, VX, VY, X, Y
from ..kernels import SIGMA, shape
from ..neighbours import candidate_scratch, cell_candidates, segment_scratch, within_support
from ..shifting import apply_shift
from .step import BLOCK, FASTMATH

FLUID, BOUNDARY, INFLOW, OUTFLOW = 0, 1, 2, 3
#: what a block of the walk computes for each of its particles
DISPLACEMENT, STRESS = 0, 1


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _tvf_block(mode, a0, a1, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code,
               h, support, order, coef, cap, shift_sorted, inv_dt, out):
    """The sorted particles a0 <= a < a1 (one work item), walked as the pair loop walks them (candidates of a cell
    copied once, neighbours appended without a branch, kernel gradients in a loop of their own): with ``mode``
    DISPLACEMENT the transport correction delta r of each FLUID particle (``tvf_displacement``), with STRESS the
    extra stress's acceleration of each FLUID and BOUNDARY particle (``tvf_stress_accel``), into ``out``."""
    inv_h = 1.0 / h
    norm_f = SIGMA[kernel_code, 1] * inv_h ** 4
    support2 = support * support
    seg_lo, seg_hi, seg_sx, seg_sy = segment_scratch(reach)
    room = 256
    start = a0
    while start < a1:
        cx, cy, cb, nbr, nr2 = candidate_scratch(room)
        fg = np.empty(room)
        cur = -1
        ncand = 0
        resume = -1
        for a in range(start, a1):
            kind_a = skind[a]
            if kind_a != FLUID and (mode == DISPLACEMENT or kind_a != BOUNDARY):
                continue
            c = cell_sorted[a]
            if c != cur:
                ncand = cell_candidates(c, fields, nx, ny, reach, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi,
                                        seg_sx, seg_sy, cx, cy, cb)
                if ncand < 0:
                    resume = a
                    break
                cur = c
            xa = fields[a, X]
            ya = fields[a, Y]
            m = within_support(xa, ya, cx, cy, ncand, support2, nbr, nr2)
            # (1/r) dW/dr: grad_a W_ab = fg (x_a - x_b); one loop per kernel, so that each vectorises
            if kernel_code == 3:
                for j in range(m):
                    q = math.sqrt(nr2[j]) * inv_h
                    fg[j] = norm_f * shape(kernel_code, q)[1] / q
            elif kernel_code == 2:
                for j in range(m):
                    q = math.sqrt(nr2[j]) * inv_h
                    fg[j] = norm_f * shape(kernel_code, q)[1] / q
            else:
                for j in range(m):
                    q = math.sqrt(nr2[j]) * inv_h
                    fg[j] = norm_f * shape(kernel_code, q)[1] / q
            vol_a2 = fields[a, VOL] * fields[a, VOL]
            i = order[a]
            if mode == DISPLACEMENT:
                sum_x = 0.0
                sum_y = 0.0
                near_in = False
                near_out = False
                for j in range(m):
                    k = nbr[j]
                    b = cb[k]
                    near_in |= skind[b] == INFLOW
                    near_out |= skind[b] == OUTFLOW
                    weight = (vol_a2 + fields[b, VOL] * fields[b, VOL]) * fg[j]
                    sum_x += weight * (xa - cx[k])
                    sum_y += weight * (ya - cy[k])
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
                out[i, 0] = dx
                out[i, 1] = dy
            else:
                # A_a = rho_a u_a (x) du~_a, row i = velocity component, column j = transport component
                dxa = shift_sorted[a, 0]
                dya = shift_sorted[a, 1]
                ra = fields[a, RHO] * inv_dt
                a00 = ra * fields[a, VX] * dxa
                a01 = ra * fields[a, VX] * dya
                a10 = ra * fields[a, VY] * dxa
                a11 = ra * fields[a, VY] * dya
                acc_x = 0.0
                acc_y = 0.0
                for j in range(m):
                    k = nbr[j]
                    b = cb[k]
                    gx = fg[j] * (xa - cx[k])
                    gy = fg[j] * (ya - cy[k])
                    dxb = shift_sorted[b, 0]
                    dyb = shift_sorted[b, 1]
                    vol_b = fields[b, VOL]
                    rb = fields[b, RHO] * inv_dt
                    w = 0.5 * (vol_a2 + vol_b * vol_b)
                    acc_x += w * ((a00 + rb * fields[b, VX] * dxb) * gx + (a01 + rb * fields[b, VX] * dyb) * gy)
                    acc_y += w * ((a10 + rb * fields[b, VY] * dxb) * gx + (a11 + rb * fields[b, VY] * dyb) * gy)
                out[i, 0] = acc_x / fields[a, MASS]
                out[i, 1] = acc_y / fields[a, MASS]
        if resume < 0:
            break
        start = resume
        room *= 2


@nb.njit(cache=True, parallel=True)
def _tvf_walk(mode, fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h, support,
              order, coef, cap, shift_sorted, inv_dt, out):
    n = fields.shape[0]
    for blk in nb.prange((n + BLOCK - 1) // BLOCK):
        _tvf_block(mode, blk * BLOCK, min(n, (blk + 1) * BLOCK), fields, skind, cell_start, cell_sorted, ncell[0],
                   ncell[1], reach, periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h, support, order,
                   coef, cap, shift_sorted, inv_dt, out)


def tvf_displacement(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h, support,
                     order, coef, cap, out_shift):
    """delta r_a = -(coef / m_a) sum_b (V_a^2 + V_b^2) grad_a W_ab for every FLUID particle a, coef = p_b dt^2 / 2
    (Adami, Hu & Adams 2013, over one kick-drift-kick step), with the buffer rules and the cap of the
    module's docstring; written to ``out_shift`` in particle order (cell-ordered inputs of gather_sorted)."""
    _tvf_walk(DISPLACEMENT, fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
              support, order, coef, cap, np.zeros((0, 2)), 0.0, out_shift)


def tvf_stress_accel(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                     support, order, shift_sorted, inv_dt, out_acc):
    """For every FLUID and BOUNDARY particle a, from the displacements delta r (``shift_sorted``, cell order; zero
    off the fluid), the acceleration of the extra stress A = rho u (x) du~, du~ = delta r / dt,
    (1 / m_a) sum_b (V_a^2 + V_b^2) (A_a + A_b) / 2 . grad_a W_ab (Adami, Hu & Adams 2013), written to
    ``out_acc`` in particle order."""
    _tvf_walk(STRESS, fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
              support, order, 0.0, 0.0, shift_sorted, inv_dt, out_acc)


def transport_step(solver, found) -> None:
    """``regularisation=tvf`` at the end of a kick-drift-kick drift (sphstudy.solver.numba.core.Solver.regularise):
    move the FLUID particles by the transport correction and keep the extra stress's acceleration (``tvf_acc``)
    for the right-hand side at the new positions.  ``found`` is Solver._shift_pass's tuple."""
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
