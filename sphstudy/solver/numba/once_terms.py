"""The pair terms of sphstudy.solver.numba.pairs_once: each pair's contributions to both of its particles, written
into the sorted-order scratch for the particle after it in cell order and into locals for the one before."""
from __future__ import annotations

import numba as nb
import numpy as np

from ..cells import MASS, P_RHO2, RHO, VOL, VX, VY
from ..physics import viscous_pair, wall_pair_velocity
from .step import FASTMATH

FLUID, BOUNDARY, INFLOW, OUTFLOW = 0, 1, 2, 3

#: columns of the sorted-order scratch: the full pass's sums, and the density pass's
DIV, APX, APY, AVX, AVY, DIFF, R2MIN = 0, 1, 2, 3, 4, 5, 7
D_DIFF, M00, M01, M11, G0, G1 = 1, 2, 3, 4, 5, 6
COLUMNS = 8


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def density_pairs_fluid(a, m, nbr, cb, cx, cy, fg, xa, ya, vxa, vya, rho_a, vol_a, renormalise, fields, grad_sorted,
                         acc):
    """``density_pairs`` where a and all its pairs are FLUID: no tests of kind, a loop with the renormalisation's
    sums and one without."""
    gax = grad_sorted[a, 0]
    gay = grad_sorted[a, 1]
    div = 0.0
    diff = 0.0
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    g0 = 0.0
    g1 = 0.0
    if renormalise:
        for j in range(m):
            k = nbr[j]
            b = cb[k]
            f_grad = fg[j]
            rx = xa - cx[k]
            ry = ya - cy[k]
            vol_b = fields[b, VOL]
            d_rho = fields[b, RHO] - rho_a
            q = f_grad * ((vxa - fields[b, VX]) * rx + (vya - fields[b, VY]) * ry)
            t = (d_rho + 0.5 * ((gax + grad_sorted[b, 0]) * rx + (gay + grad_sorted[b, 1]) * ry)) * f_grad
            cxx = f_grad * rx * rx
            cxy = f_grad * rx * ry
            cyy = f_grad * ry * ry
            gx = f_grad * d_rho * rx
            gy = f_grad * d_rho * ry
            div += vol_b * q
            diff += vol_b * t
            m00 -= vol_b * cxx
            m01 -= vol_b * cxy
            m11 -= vol_b * cyy
            g0 += vol_b * gx
            g1 += vol_b * gy
            acc[b, DIV] += vol_a * q
            acc[b, D_DIFF] -= vol_a * t
            acc[b, M00] -= vol_a * cxx
            acc[b, M01] -= vol_a * cxy
            acc[b, M11] -= vol_a * cyy
            acc[b, G0] += vol_a * gx
            acc[b, G1] += vol_a * gy
        acc[a, M00] += m00
        acc[a, M01] += m01
        acc[a, M11] += m11
        acc[a, G0] += g0
        acc[a, G1] += g1
    else:
        for j in range(m):
            k = nbr[j]
            b = cb[k]
            f_grad = fg[j]
            rx = xa - cx[k]
            ry = ya - cy[k]
            vol_b = fields[b, VOL]
            q = f_grad * ((vxa - fields[b, VX]) * rx + (vya - fields[b, VY]) * ry)
            d_rho = fields[b, RHO] - rho_a
            t = (d_rho + 0.5 * ((gax + grad_sorted[b, 0]) * rx + (gay + grad_sorted[b, 1]) * ry)) * f_grad
            div += vol_b * q
            diff += vol_b * t
            acc[b, DIV] += vol_a * q
            acc[b, D_DIFF] -= vol_a * t
    acc[a, DIV] += div
    acc[a, D_DIFF] += diff


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def density_pairs(a, m, nbr, cb, cx, cy, fg, xa, ya, vxa, vya, rho_a, vol_a, is_fluid_a, recv_a, renormalise, fields,
                   skind, grad_sorted, acc):
    """The density pass's pairs of a: Eq. (1), the delta-SPH term over the fluid phase (with the Antuono et al.
    2010 gradients of ``grad_sorted``; zeros: Molteni & Colagrossi 2009) and the sums of the renormalised density
    gradient (Randles & Libersky 1996), both sides of each pair."""
    gax = grad_sorted[a, 0]
    gay = grad_sorted[a, 1]
    div = 0.0
    diff = 0.0
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    g0 = 0.0
    g1 = 0.0
    for j in range(m):
        k = nbr[j]
        b = cb[k]
        f_grad = fg[j]
        rx = xa - cx[k]
        ry = ya - cy[k]
        vol_b = fields[b, VOL]
        q = f_grad * ((vxa - fields[b, VX]) * rx + (vya - fields[b, VY]) * ry)
        kind_b = skind[b]
        if recv_a:
            div += vol_b * q
        if kind_b == FLUID or kind_b == BOUNDARY:
            acc[b, DIV] += vol_a * q
        if fluid_phase(is_fluid_a, skind[a]) and kind_b != BOUNDARY:
            d_rho = fields[b, RHO] - rho_a
            t = (d_rho + 0.5 * ((gax + grad_sorted[b, 0]) * rx + (gay + grad_sorted[b, 1]) * ry)) * f_grad
            if is_fluid_a:
                diff += vol_b * t
            if kind_b == FLUID:
                acc[b, D_DIFF] -= vol_a * t
            if renormalise:
                cxx = f_grad * rx * rx
                cxy = f_grad * rx * ry
                cyy = f_grad * ry * ry
                gx = f_grad * d_rho * rx
                gy = f_grad * d_rho * ry
                if is_fluid_a:
                    m00 -= vol_b * cxx
                    m01 -= vol_b * cxy
                    m11 -= vol_b * cyy
                    g0 += vol_b * gx
                    g1 += vol_b * gy
                if kind_b == FLUID:
                    acc[b, M00] -= vol_a * cxx
                    acc[b, M01] -= vol_a * cxy
                    acc[b, M11] -= vol_a * cyy
                    acc[b, G0] += vol_a * gx
                    acc[b, G1] += vol_a * gy
    acc[a, DIV] += div
    acc[a, D_DIFF] += diff
    if renormalise:
        acc[a, M00] += m00
        acc[a, M01] += m01
        acc[a, M11] += m11
        acc[a, G0] += g0
        acc[a, G1] += g1


@nb.njit(inline="always")
def fluid_phase(is_fluid_a, kind_a):
    """Whether the pair's first particle is of the fluid phase (FLUID, INFLOW, OUTFLOW): the delta-SPH term and
    the gradient sums join fluid-phase particles only, and only a FLUID particle receives them."""
    return is_fluid_a or kind_a == INFLOW or kind_a == OUTFLOW


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def general_pairs(a, m, nbr, cb, cx, cy, fg, d2, nr2, xa, ya, vxa, vya, rho_a, m_a, vol_a, kind_a, recv_a, fields,
                   skind, wall, visc_code, mu, beta_max, wall_code, acc):
    """The full pass's pairs of a (paper Eqs. (1)-(2)) with tests of kind: the wall's velocity in the viscous term
    (physics.wall_pair_velocity: Adami et al. 2012 Eq. (23) with ``wall_code`` 1, the no-slip factor of Morris et
    al. 1997 with 0), the delta-SPH term within the fluid phase (Molteni & Colagrossi 2009) and the closest distance
    between FLUID particles, each side only for a particle that is acted upon."""
    pa_term = fields[a, P_RHO2]
    mu_over_rho_a = mu / rho_a
    div = 0.0
    diff = 0.0
    apx = 0.0
    apy = 0.0
    avx = 0.0
    avy = 0.0
    r2min = np.inf
    for j in range(m):
        k = nbr[j]
        b = cb[k]
        rx = xa - cx[k]
        ry = ya - cy[k]
        r2 = nr2[j]
        f_grad = fg[j]
        kind_b = skind[b]
        recv_b = kind_b == FLUID or kind_b == BOUNDARY
        gx = f_grad * rx
        gy = f_grad * ry
        m_b = fields[b, MASS]
        rho_b = fields[b, RHO]
        vol_b = fields[b, VOL]
        vx = vxa - fields[b, VX]
        vy = vya - fields[b, VY]
        q = vx * gx + vy * gy
        pp = pa_term + fields[b, P_RHO2]
        if kind_a == BOUNDARY or kind_b == BOUNDARY:
            fluid_first = kind_b == BOUNDARY
            w = b if fluid_first else np.uint64(a)
            vx, vy = wall_pair_velocity(wall_code, beta_max, fluid_first, wall[w, 0], wall[w, 1], wall[w, 2], vx, vy,
                                        rx, ry, vxa if fluid_first else fields[b, VX],
                                        vya if fluid_first else fields[b, VY])
        else:
            d_rho = (rho_b - rho_a) * f_grad
            if kind_a == FLUID:
                diff += vol_b * d_rho
            if kind_b == FLUID:
                acc[b, DIFF] -= vol_a * d_rho
                if kind_a == FLUID:
                    r2min = min(r2min, r2)
                    acc[b, R2MIN] = min(acc[b, R2MIN], r2)
        if recv_a:
            div += vol_b * q
            apx -= m_b * pp * gx
            apy -= m_b * pp * gy
            dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, rho_b, mu, mu_over_rho_a, vx, vy, rx, ry, r2,
                                    f_grad, d2[j])
            avx += dvx
            avy += dvy
        if recv_b:
            acc[b, DIV] += vol_a * q
            acc[b, APX] += m_a * pp * gx
            acc[b, APY] += m_a * pp * gy
            dvx, dvy = viscous_pair(visc_code, 2, m_a, vol_a, rho_b, rho_a, mu, mu / rho_b, -vx, -vy, -rx, -ry, r2,
                                    f_grad, d2[j])
            acc[b, AVX] += dvx
            acc[b, AVY] += dvy
    acc[a, DIV] += div
    acc[a, DIFF] += diff
    acc[a, APX] += apx
    acc[a, APY] += apy
    acc[a, AVX] += avx
    acc[a, AVY] += avy
    acc[a, R2MIN] = min(acc[a, R2MIN], r2min)
