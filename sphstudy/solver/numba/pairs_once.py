"""Each pair once: the pair sums of paper Eqs. (1) and (2) evaluated once per pair of neighbours and added to both
particles, for the passes that keep no neighbour lists (one smoothing length, or one per particle with each pair at
h_ab = (h_a + h_b) / 2, Vacondio et al. 2013).

The pair terms are antisymmetric (pressure, Morris et al. 1997 viscosity and the other viscosities of paper
Eqs. (6)-(9), the delta-SPH diffusion) or symmetric (the continuity sum, the renormalisation matrix), each
side weighted by the other particle's mass or volume, so one evaluation serves both particles: the kernel
gradient, the pair's velocity and the viscous term are computed half as often as in the gather of
``sphstudy.solver.numba.step.pair_sums``, whose docstring gives the physics and the rules of the particle
kinds this walk keeps (a BOUNDARY particle sums over the fluid only, INFLOW and OUTFLOW particles are not acted
upon, the wall rules, delta-SPH within the fluid phase).  The sums add in another order: results agree with the
gather's to round-off (``tests/test_pairs_once.py``).

A particle a takes its pairs with the particles after it in cell order (sorted index b > a).  Those lie in its
own cell row and the ``reach`` rows above it, or across a periodic lower edge in the last ``reach`` rows.  The
cell rows are cut into stripes of at least 2 reach rows (an even number of stripes where y is periodic): the
even stripes write disjoint rows and run in parallel, then the odd ones.  Every particle's sums add in the same
order whatever the number of threads, so the results do not depend on it.  Each stripe keeps the pair loop's
lessons (sphstudy.solver.numba.step): a cell's candidates copied once, the neighbours appended without a branch,
the kernel values one loop per kernel, an all-FLUID loop without tests of kind.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..cells import MASS, P_RHO2, RHO, VOL, VX, VY, X, Y
from ..kernels import SIGMA, mixed_gradients, uniform_gradients
from ..neighbours import cell_segments, within_mixed_support, within_pair_support
from .once_terms import (
    APX,
    APY,
    AVX,
    AVY,
    BOUNDARY,
    COLUMNS,
    D_DIFF,
    DIFF,
    DIV,
    FLUID,
    G0,
    G1,
    INFLOW,
    M00,
    M01,
    M11,
    OUTFLOW,
    R2MIN,
    density_pairs,
    density_pairs_fluid,
    general_pairs,
)
from .step import FASTMATH


def once_scratch(rows: int) -> np.ndarray:
    """The scratch of ``pairs_once`` for up to ``rows`` sorted particles: zeros, and +inf in the R2MIN column; each
    call leaves it so."""
    out = np.zeros((rows, COLUMNS))
    out[:, R2MIN] = np.inf
    return out


@nb.njit(cache=True)
def stripe_rows(ny, reach, periodic_y):
    """(number of stripes, rows per stripe): at least 2 reach rows each, the last taking the remainder, an even
    number where y is periodic (a pair across the lower edge writes the last stripe's last rows)."""
    height = 2 * reach
    count = max(1, ny // height)
    if periodic_y and count % 2 == 1 and count > 1:
        count -= 1
    return count, height


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _stripe(a0, a1, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code,
            visc_code, h, support, sh, sreach, mu, beta_max, wall_code, delta_hc, density_only, grad_sorted,
            renormalise, acc):
    """The pairs of the sorted particles a0 <= a < a1 with the particles after them, added to both in ``acc``."""
    variable_h = sh.shape[0] > 0  # a smoothing length per particle: each pair's kernel at h_ab = (h_a + h_b) / 2
    kappa_q = 0.25 * (support / h) ** 2
    inv_h = 1.0 / h
    norm = SIGMA[kernel_code, 1] / (h * h) * inv_h * inv_h
    support2 = support * support
    need_d2 = visc_code >= 2 and not density_only
    nseg_max = 2 * (2 * reach + 1)
    seg_lo = np.empty(nseg_max, dtype=np.uint64)
    seg_hi = np.empty(nseg_max, dtype=np.uint64)
    seg_sx = np.empty(nseg_max)
    seg_sy = np.empty(nseg_max)
    cap = 128
    start = a0
    while start < a1:
        cx = np.empty(cap)
        cy = np.empty(cap)
        cb = np.empty(cap, dtype=np.uint64)
        nbr = np.empty(cap, dtype=np.uint64)
        nr2 = np.empty(cap)
        fg = np.empty(cap)
        d2 = np.zeros(cap)
        ch, nhs = np.empty(cap if variable_h else 0), np.empty(cap if variable_h else 0)  # candidates' h; h_a + h_b
        cur, cur_reach = -1, -1
        ncand = 0
        all_fluid = True
        resume = -1
        for a in range(start, a1):
            c = cell_sorted[a]
            reach_a = sreach[a] if variable_h else reach
            if c != cur or reach_a != cur_reach:
                # the cells' ranges from this cell's first particle on: the rows below hold only earlier ones
                ns = cell_segments(c, nx, ny, reach_a, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi, seg_sx,
                                   seg_sy)
                first = np.uint64(cell_start[c])
                ncand = 0
                for s in range(ns):
                    if seg_hi[s] > first:
                        ncand += seg_hi[s] - max(seg_lo[s], first)
                if ncand > cap:
                    resume = a
                    break
                cur, cur_reach = c, reach_a
                k = np.uint64(0)
                kinds_or = 0
                for s in range(ns):
                    if seg_hi[s] <= first:
                        continue
                    for b in range(max(seg_lo[s], first), seg_hi[s]):
                        cx[k] = fields[b, X] + seg_sx[s]
                        cy[k] = fields[b, Y] + seg_sy[s]
                        cb[k] = b
                        kinds_or |= skind[b]
                        k += np.uint64(1)
                if variable_h:
                    for j in range(ncand):
                        ch[j] = sh[cb[j]]
                all_fluid = kinds_or == FLUID
            kind_a = skind[a]
            is_fluid_a = kind_a == FLUID
            ua = np.uint64(a)
            xa = fields[a, X]
            ya = fields[a, Y]
            # pairs with later particles inside the support; a particle that is not FLUID pairs with the fluid only
            m = 0
            if variable_h:
                m = within_mixed_support(xa, ya, sh[a], cx, cy, ch, cb, skind, ncand, kappa_q, not is_fluid_a, nbr,
                                         nr2, nhs, ua + np.uint64(1))
            else:
                m = within_pair_support(xa, ya, cx, cy, cb, skind, ncand, support2, not is_fluid_a, nbr, nr2,
                                        ua + np.uint64(1))
            if variable_h:
                mixed_gradients(kernel_code, nhs, nr2, m, need_d2, fg, d2)
            else:
                uniform_gradients(kernel_code, nr2, m, need_d2, norm, inv_h, fg, d2)
            if m == 0:
                continue
            recv_a = kind_a == FLUID or kind_a == BOUNDARY
            vxa = fields[a, VX]
            vya = fields[a, VY]
            rho_a = fields[a, RHO]
            m_a = fields[a, MASS]
            vol_a = fields[a, VOL]
            if density_only and is_fluid_a and all_fluid:
                density_pairs_fluid(a, m, nbr, cb, cx, cy, fg, xa, ya, vxa, vya, rho_a, vol_a, renormalise, fields,
                                     grad_sorted, acc)
            elif density_only:
                density_pairs(a, m, nbr, cb, cx, cy, fg, xa, ya, vxa, vya, rho_a, vol_a, is_fluid_a, recv_a,
                               renormalise, fields, skind, grad_sorted, acc)
            elif is_fluid_a and all_fluid and visc_code == 0:
                # all FLUID, the Morris viscosity (the paper's): no tests of kind, one division a pair
                pa_term = fields[a, P_RHO2]
                two_mu_a = 2.0 * mu / rho_a
                div = 0.0
                apx = 0.0
                apy = 0.0
                avx = 0.0
                avy = 0.0
                r2min = np.inf
                for j in range(m):
                    r2min = min(r2min, nr2[j])
                for j in range(m):
                    k = nbr[j]
                    b = cb[k]
                    rx = xa - cx[k]
                    ry = ya - cy[k]
                    f_grad = fg[j]
                    gx = f_grad * rx
                    gy = f_grad * ry
                    vx = vxa - fields[b, VX]
                    vy = vya - fields[b, VY]
                    q = vx * gx + vy * gy
                    div += fields[b, VOL] * q
                    acc[b, DIV] += vol_a * q
                    pp = pa_term + fields[b, P_RHO2]
                    m_b = fields[b, MASS]
                    apx -= m_b * pp * gx
                    apy -= m_b * pp * gy
                    acc[b, APX] += m_a * pp * gx
                    acc[b, APY] += m_a * pp * gy
                    # 2 mu / (rho_a rho_b) F v_ab, times the other's mass (paper Eq. (6))
                    visc = two_mu_a * f_grad / fields[b, RHO]
                    avx += m_b * visc * vx
                    avy += m_b * visc * vy
                    acc[b, AVX] -= m_a * visc * vx
                    acc[b, AVY] -= m_a * visc * vy
                    acc[b, R2MIN] = min(acc[b, R2MIN], nr2[j])
                if delta_hc != 0.0:
                    diff = 0.0
                    for j in range(m):
                        b = cb[nbr[j]]
                        d_rho = (fields[b, RHO] - rho_a) * fg[j]
                        diff += fields[b, VOL] * d_rho
                        acc[b, DIFF] -= vol_a * d_rho
                    acc[a, DIFF] += diff
                acc[a, DIV] += div
                acc[a, APX] += apx
                acc[a, APY] += apy
                acc[a, AVX] += avx
                acc[a, AVY] += avy
                acc[a, R2MIN] = min(acc[a, R2MIN], r2min)
            else:
                general_pairs(a, m, nbr, cb, cx, cy, fg, d2, nr2, xa, ya, vxa, vya, rho_a, m_a, vol_a, kind_a, recv_a,
                               fields, skind, wall, visc_code, mu, beta_max, wall_code, acc)
        if resume < 0:
            break
        start = resume
        cap = 2 * cap


@nb.njit(cache=True, parallel=True)
def pairs_once(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, visc_code,
               h, support, sh, sreach, mu, beta_max, wall_code, delta_hc, density_only, grad_sorted, grad_out,
               renormalise, order, acc_p, acc_v, drho, min_r2, acc):
    """``pair_sums`` without kept lists (its arguments and outputs, the same physics; ``sh``, ``sreach`` empty or a
    smoothing length per particle and the reach of its pairs), each pair evaluated once; ``acc`` is the scratch of
    ``once_scratch`` (at least as many rows as particles), left as it was found."""
    n = fields.shape[0]
    variable_h = sh.shape[0] > 0
    nx, ny = ncell[0], ncell[1]
    count, height = stripe_rows(ny, reach, periodic[1])
    for parity in range(2):
        for half in nb.prange((count - parity + 1) // 2):
            s = 2 * half + parity
            row_hi = ny if s == count - 1 else (s + 1) * height
            _stripe(cell_start[s * height * nx], cell_start[row_hi * nx], fields, skind, wall, cell_start,
                    cell_sorted, nx, ny, reach, periodic[0], periodic[1], box_len[0], box_len[1], kernel_code,
                    visc_code, h, support, sh, sreach, mu, beta_max, wall_code, delta_hc, density_only, grad_sorted,
                    renormalise, acc)
    for a in nb.prange(n):
        i = order[a]
        kind_a = skind[a]
        if kind_a == INFLOW or kind_a == OUTFLOW:
            drho[i] = 0.0
            if not density_only:
                acc_p[i, 0] = 0.0
                acc_p[i, 1] = 0.0
                acc_v[i, 0] = 0.0
                acc_v[i, 1] = 0.0
                min_r2[i] = np.inf
        elif density_only:
            # with a smoothing length per particle the diffusion takes the particle's own: delta h_a Cs
            delta_a = delta_hc * (sh[a] / h) if variable_h else delta_hc
            drho[i] = fields[a, RHO] * acc[a, DIV] - 2.0 * delta_a * acc[a, D_DIFF]
            if renormalise and kind_a == FLUID:
                m00, m01, m11, g0, g1 = acc[a, M00], acc[a, M01], acc[a, M11], acc[a, G0], acc[a, G1]
                det = m00 * m11 - m01 * m01
                if det > 1e-2:
                    grad_out[i, 0] = (m11 * g0 - m01 * g1) / det
                    grad_out[i, 1] = (m00 * g1 - m01 * g0) / det
                else:
                    grad_out[i, 0] = g0
                    grad_out[i, 1] = g1
        else:
            delta_a = delta_hc * (sh[a] / h) if variable_h else delta_hc
            drho[i] = fields[a, RHO] * acc[a, DIV] - 2.0 * delta_a * acc[a, DIFF]
            acc_p[i, 0] = acc[a, APX]
            acc_p[i, 1] = acc[a, APY]
            acc_v[i, 0] = acc[a, AVX]
            acc_v[i, 1] = acc[a, AVY]
            min_r2[i] = acc[a, R2MIN] if kind_a == FLUID else np.inf
        for col in range(COLUMNS):
            acc[a, col] = 0.0
        acc[a, R2MIN] = np.inf
