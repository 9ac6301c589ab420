"""The compiled hot step: cell-linked-list neighbour search and the SPH right-hand side.

One compiled loop for all kernel x viscosity x EOS combinations, branching on small integer
codes (the branches are constant through a run and so predicted).  It compiles once and caches
on disk (``cache=True``), which a closure-per-combination factory cannot do.

Work is a gather: each particle sums over its neighbours into locals and writes its own
entries once, so results do not depend on the number of threads.

Particle kinds (sphstudy.registry): FLUID particles carry Eqs. (1) and (2); BOUNDARY particles
(walls, the cylinder) are fixed in place but carry Eq. (1) and Eq. (2) so that the force on the
body is the sum of m a over its particles (paper Section 2.4.1); INFLOW and OUTFLOW particles act
on the fluid but are not acted upon (paper Section 2.4.2, Federico et al. 2012).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import SIGMA, grad_factor, shape
from .physics import pressure, viscous_pair

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4


@nb.njit(cache=True)
def build_cells(pos, kind, n, lo, ncell, cell_size):
    """Counting-sort the live particles into a 2D cell grid (Hockney and Eastwood 1988).

    Returns (order, cell_start, cell_of_sorted, n_live): ``order[k]`` is the particle index of
    the k-th particle in cell order; particles of cell c are order[cell_start[c]:cell_start[c+1]].
    Particles outside the grid are clamped into the edge cells (their distances are still exact).
    """
    nx, ny = ncell[0], ncell[1]
    ncells = nx * ny
    cell_of = np.empty(n, dtype=np.int64)
    counts = np.zeros(ncells + 1, dtype=np.int64)
    n_live = 0
    for i in range(n):
        if kind[i] == DEAD:
            cell_of[i] = -1
            continue
        cx = int((pos[i, 0] - lo[0]) / cell_size[0])
        cy = int((pos[i, 1] - lo[1]) / cell_size[1])
        cx = min(max(cx, 0), nx - 1)
        cy = min(max(cy, 0), ny - 1)
        c = cy * nx + cx
        cell_of[i] = c
        counts[c + 1] += 1
        n_live += 1
    for c in range(ncells):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    fill = counts[:-1].copy()
    order = np.empty(n_live, dtype=np.int64)
    cell_sorted = np.empty(n_live, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        if c < 0:
            continue
        k = fill[c]
        order[k] = i
        cell_sorted[k] = c
        fill[c] = k + 1
    return order, cell_start, cell_sorted, n_live


@nb.njit(cache=True, parallel=True)
def gather_sorted(order, pos, vel, rho, mass, kind, normal, depth, eos_code, rho0, cs, p0):
    """Copy the particle fields into cell order, for contiguous access in the pair loop,
    with the per-particle factors of the pair sums precomputed: P / rho^2 and the volume m / rho."""
    n = order.shape[0]
    spos = np.empty((n, 2))
    svel = np.empty((n, 2))
    srho = np.empty(n)
    sp = np.empty(n)
    svol = np.empty(n)
    smass = np.empty(n)
    skind = np.empty(n, dtype=np.int8)
    snormal = np.empty((n, 2))
    sdepth = np.empty(n)
    for k in nb.prange(n):
        i = order[k]
        spos[k, 0] = pos[i, 0]
        spos[k, 1] = pos[i, 1]
        svel[k, 0] = vel[i, 0]
        svel[k, 1] = vel[i, 1]
        srho[k] = rho[i]
        sp[k] = pressure(eos_code, rho[i], rho0, cs, p0) / (rho[i] * rho[i])
        svol[k] = mass[i] / rho[i]
        smass[k] = mass[i]
        skind[k] = kind[i]
        snormal[k, 0] = normal[i, 0]
        snormal[k, 1] = normal[i, 1]
        sdepth[k] = depth[i]
    return spos, svel, srho, sp, svol, smass, skind, snormal, sdepth


@nb.njit(cache=True, parallel=True, fastmath=True)
def pair_sums(spos, svel, srho, sp_over_rho2, svol, smass, skind, snormal, sdepth, cell_start, cell_sorted,
              ncell, reach, periodic, box_len, kernel_code, visc_code, h, support, mu, beta_max):
    """Continuity, paper Eq. (1), and momentum, paper Eq. (2), for every particle in cell order.

    Cells are at least support / reach wide, so the neighbours of a particle lie within
    ``reach`` cells in each direction.

    Returns (acc_p, acc_v, drho, min_r2): pressure and viscous accelerations, d rho / dt, and the
    smallest squared distance from each fluid particle to another fluid particle (a clumping
    measure).  INFLOW/OUTFLOW rows are zero.

    No-slip at BOUNDARY particles: for the viscous term only, the relative velocity of fluid a and
    boundary b is beta (v_a - v_b) with beta = min(beta_max, 1 + d_b / d_a), d_b the depth of b
    below the surface and d_a the distance of a above the tangent plane through b's surface point
    (Morris et al. 1997, Takeda et al. 1994; paper Section 2.4.1).
    """
    n = spos.shape[0]
    nx, ny = ncell[0], ncell[1]
    lx, ly = box_len[0], box_len[1]
    per_x, per_y = periodic[0], periodic[1]
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] / (h * h)
    norm_f = sigma * inv_h * inv_h
    norm_d2 = sigma * inv_h * inv_h
    support2 = support * support
    need_d2 = visc_code >= 2
    acc_p = np.zeros((n, 2))
    acc_v = np.zeros((n, 2))
    drho = np.zeros(n)
    min_r2 = np.full(n, np.inf)
    for a in nb.prange(n):
        kind_a = skind[a]
        if kind_a == INFLOW or kind_a == OUTFLOW:
            continue
        is_fluid_a = kind_a == FLUID
        xa = spos[a, 0]
        ya = spos[a, 1]
        vxa = svel[a, 0]
        vya = svel[a, 1]
        rho_a = srho[a]
        pa_term = sp_over_rho2[a]
        mu_over_rho_a = mu / rho_a
        c = cell_sorted[a]
        cy = c // nx
        cx = c - cy * nx
        sum_div = 0.0
        apx = 0.0
        apy = 0.0
        avx = 0.0
        avy = 0.0
        r2min = np.inf
        for oy in range(-reach, reach + 1):
            jy = cy + oy
            shift_y = 0.0
            if jy < 0:
                if not per_y:
                    continue
                jy += ny
                shift_y = -ly
            elif jy >= ny:
                if not per_y:
                    continue
                jy -= ny
                shift_y = ly
            # the cells of one row are contiguous in cell order: at most two ranges per row
            row = jy * nx
            n_seg = 1
            lo1 = cx - reach
            hi1 = cx + reach
            sh1 = 0.0
            lo2 = 0
            hi2 = -1
            sh2 = 0.0
            if per_x:
                if lo1 < 0:
                    n_seg = 2
                    lo2, hi2, sh2 = lo1 + nx, nx - 1, -lx
                    lo1 = 0
                elif hi1 >= nx:
                    n_seg = 2
                    lo2, hi2, sh2 = 0, hi1 - nx, lx
                    hi1 = nx - 1
            else:
                lo1 = max(lo1, 0)
                hi1 = min(hi1, nx - 1)
            for seg in range(n_seg):
                if seg == 0:
                    b_first = cell_start[row + lo1]
                    b_end = cell_start[row + hi1 + 1]
                    shift_x = sh1
                else:
                    b_first = cell_start[row + lo2]
                    b_end = cell_start[row + hi2 + 1]
                    shift_x = sh2
                for b in range(b_first, b_end):
                    if b == a:
                        continue
                    kind_b = skind[b]
                    if not is_fluid_a and kind_b != FLUID:
                        continue  # boundary particles see only the fluid
                    rx = xa - (spos[b, 0] + shift_x)
                    ry = ya - (spos[b, 1] + shift_y)
                    r2 = rx * rx + ry * ry
                    if r2 >= support2 or r2 == 0.0:
                        continue
                    q = np.sqrt(r2) * inv_h
                    f_grad = norm_f * grad_factor(kernel_code, q)
                    gx = f_grad * rx
                    gy = f_grad * ry
                    m_b = smass[b]
                    rho_b = srho[b]
                    vx = vxa - svel[b, 0]
                    vy = vya - svel[b, 1]
                    vol_b = svol[b]
                    sum_div += vol_b * (vx * gx + vy * gy)
                    pcoef = m_b * (pa_term + sp_over_rho2[b])
                    apx -= pcoef * gx
                    apy -= pcoef * gy
                    if kind_b == BOUNDARY or not is_fluid_a:
                        if is_fluid_a:
                            d_wall = sdepth[b]
                            d_fluid = rx * snormal[b, 0] + ry * snormal[b, 1] - d_wall
                        else:
                            d_wall = sdepth[a]
                            d_fluid = -(rx * snormal[a, 0] + ry * snormal[a, 1]) - d_wall
                        beta = beta_max
                        if d_fluid > 0.0:
                            beta = min(beta_max, 1.0 + d_wall / d_fluid)
                        vx *= beta
                        vy *= beta
                    elif kind_b == FLUID and r2 < r2min:
                        r2min = r2
                    d2w = 0.0
                    if need_d2:
                        d2w = norm_d2 * shape(kernel_code, q)[2]
                    dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, rho_b, mu, mu_over_rho_a,
                                            vx, vy, rx, ry, r2, f_grad, d2w)
                    avx += dvx
                    avy += dvy
        drho[a] = rho_a * sum_div
        acc_p[a, 0] = apx
        acc_p[a, 1] = apy
        acc_v[a, 0] = avx
        acc_v[a, 1] = avy
        min_r2[a] = r2min
    return acc_p, acc_v, drho, min_r2


@nb.njit(cache=True, parallel=True)
def scatter_rhs(order, acc_p, acc_v, drho, min_r2, out_acc_p, out_acc_v, out_drho, out_min_r2):
    """Write cell-ordered results back to particle order (rows of dead particles are untouched)."""
    for k in nb.prange(order.shape[0]):
        i = order[k]
        out_acc_p[i, 0] = acc_p[k, 0]
        out_acc_p[i, 1] = acc_p[k, 1]
        out_acc_v[i, 0] = acc_v[k, 0]
        out_acc_v[i, 1] = acc_v[k, 1]
        out_drho[i] = drho[k]
        out_min_r2[i] = min_r2[k]
