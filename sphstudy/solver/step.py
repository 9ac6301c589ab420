"""The compiled hot step: cell-linked-list neighbour search and the SPH right-hand side.

One set of compiled functions serves all kernel x viscosity x EOS combinations, selected by small
integer codes, and caches on disk (``cache=True``), which a closure-per-combination factory
cannot do.  The codes are tested once per particle, outside the loops over its neighbours, and
each branch runs a loop written for one kernel or one viscosity (the code is a constant there
after inlining, so LLVM folds the other cases away and can vectorise).  Testing the codes
inside the pair loop, as a first version did, kept that loop scalar and full of branches.

Work is a gather: each particle sums over its neighbours into locals and writes its own
entries once, so results do not depend on the number of threads.

Per particle the pair work runs in three short passes over small scratch arrays that stay in
L1 cache:
  1. candidates: the particles of the 5 x 5 cells around the particle's cell, with periodic
     shifts applied, are copied once per cell into contiguous arrays (shared by all particles
     of the cell); each particle then computes r^2 to every candidate and appends those inside
     the support *without a branch* (the store is unconditional and the count grows by the
     comparison), since about half the candidates are outside and a branch on that mispredicts;
  2. kernel: F = (1/r) dW/dr (and d2W/dr2 where the viscosity needs it) for all neighbours,
     one loop per kernel;
  3. physics: Eqs. (1) and (2), one loop per viscosity; particles whose neighbourhood is all
     FLUID take a loop with no per-pair tests of particle kind, the others the general loop.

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

#: fast-math without 'nnan'/'ninf' (min_r2 starts at +inf, so infinities must compare honestly)
#: and without 'afn': reassociation and contraction only, which is what lets the sums vectorise
FASTMATH = {"nsz", "arcp", "contract", "reassoc"}

#: particles per parallel work item; each item allocates its own scratch arrays once
BLOCK = 256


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
    with the per-particle factors of the pair sums precomputed: P / rho^2 and the volume m / rho.

    Vectors are split into separate x and y arrays (structure of arrays), so that the candidate
    loop of ``pair_sums`` reads unit-stride 1D arrays.  Returns
    (x, y, vx, vy, rho, P/rho^2, volume, mass, kind, normal_x, normal_y, depth), the leading
    arguments of ``pair_sums``.
    """
    n = order.shape[0]
    sx = np.empty(n)
    sy = np.empty(n)
    svx = np.empty(n)
    svy = np.empty(n)
    srho = np.empty(n)
    sp = np.empty(n)
    svol = np.empty(n)
    smass = np.empty(n)
    skind = np.empty(n, dtype=np.int8)
    snx = np.empty(n)
    sny = np.empty(n)
    sdepth = np.empty(n)
    for k in nb.prange(n):
        i = order[k]
        sx[k] = pos[i, 0]
        sy[k] = pos[i, 1]
        svx[k] = vel[i, 0]
        svy[k] = vel[i, 1]
        r = rho[i]
        srho[k] = r
        sp[k] = pressure(eos_code, r, rho0, cs, p0) / (r * r)
        svol[k] = mass[i] / r
        smass[k] = mass[i]
        skind[k] = kind[i]
        snx[k] = normal[i, 0]
        sny[k] = normal[i, 1]
        sdepth[k] = depth[i]
    return sx, sy, svx, svy, srho, sp, svol, smass, skind, snx, sny, sdepth


@nb.njit(cache=True, inline="always")
def _cell_segments(c, nx, ny, reach, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi, seg_sx, seg_sy):
    """The ranges of sorted particles in the (2 reach + 1)^2 cells around cell c, with the
    periodic shift to add to their positions; returns the number of ranges.

    The cells of one row are contiguous in cell order, so a row is one range, or two where it
    wraps around a periodic x axis.  Ranges come row by row, the unwrapped one first.
    """
    cy = c // nx
    cx = c - cy * nx
    ns = 0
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
        row = jy * nx
        lo1 = cx - reach
        hi1 = cx + reach
        wrap = 0
        lo2 = 0
        hi2 = -1
        sh2 = 0.0
        if per_x:
            if lo1 < 0:
                wrap = 1
                lo2, hi2, sh2 = lo1 + nx, nx - 1, -lx
                lo1 = 0
            elif hi1 >= nx:
                wrap = 1
                lo2, hi2, sh2 = 0, hi1 - nx, lx
                hi1 = nx - 1
        else:
            lo1 = max(lo1, 0)
            hi1 = min(hi1, nx - 1)
        seg_lo[ns] = cell_start[row + lo1]
        seg_hi[ns] = cell_start[row + hi1 + 1]
        seg_sx[ns] = 0.0
        seg_sy[ns] = shift_y
        ns += 1
        if wrap:
            seg_lo[ns] = cell_start[row + lo2]
            seg_hi[ns] = cell_start[row + hi2 + 1]
            seg_sx[ns] = sh2
            seg_sy[ns] = shift_y
            ns += 1
    return ns


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _pair_block(a0, a1, sx, sy, svx, svy, srho, sp_over_rho2, svol, smass, skind, snx, sny, sdepth,
                cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, visc_code, h,
                support, mu, beta_max, acc_p, acc_v, drho, min_r2):
    """Eqs. (1) and (2) for the sorted particles a0 <= a < a1 (one parallel work item).

    Everything that touches arrays is written out in this one function on purpose: a call to
    another compiled function that takes arrays increments and decrements their reference counts
    (atomic operations on counters shared by all threads), which cost more than the pair work
    and made two threads slower than one.  Only scalar functions (kernel shapes, viscous
    terms) are called; LLVM inlines them and folds their code branches where the code is a
    literal.  error_model="numpy" drops the division-by-zero checks (r = 0 never reaches a
    division: such pairs are not selected).
    """
    nx, ny = ncell[0], ncell[1]
    lx, ly = box_len[0], box_len[1]
    per_x, per_y = periodic[0], periodic[1]
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] / (h * h)
    norm_f = sigma * inv_h * inv_h
    norm_d2 = sigma * inv_h * inv_h
    support2 = support * support
    need_d2 = visc_code >= 2
    nseg_max = 2 * (2 * reach + 1)
    seg_lo = np.empty(nseg_max, dtype=np.int64)
    seg_hi = np.empty(nseg_max, dtype=np.int64)
    seg_sx = np.empty(nseg_max)
    seg_sy = np.empty(nseg_max)
    # candidates of the current cell: shifted positions and sorted index (unsigned, so that
    # indexing with it needs no negative-index wraparound) ...
    cap = 64
    cx = np.empty(cap)
    cy = np.empty(cap)
    cb = np.empty(cap, dtype=np.uint64)
    # ... and the neighbour list of the current particle
    nbr = np.empty(cap, dtype=np.uint64)
    nrx = np.empty(cap)
    nry = np.empty(cap)
    nr2 = np.empty(cap)
    fg = np.empty(cap)
    d2 = np.zeros(cap)
    cur = -1
    ncand = 0
    all_fluid = True
    for a in range(a0, a1):
        kind_a = skind[a]
        if kind_a == INFLOW or kind_a == OUTFLOW:
            continue
        c = cell_sorted[a]
        if c != cur:
            cur = c
            ns = _cell_segments(c, nx, ny, reach, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi,
                                seg_sx, seg_sy)
            ncand = 0
            for s in range(ns):
                ncand += seg_hi[s] - seg_lo[s]
            if ncand > cap:
                cap = max(ncand, 2 * cap)
                cx = np.empty(cap)
                cy = np.empty(cap)
                cb = np.empty(cap, dtype=np.uint64)
                nbr = np.empty(cap, dtype=np.uint64)
                nrx = np.empty(cap)
                nry = np.empty(cap)
                nr2 = np.empty(cap)
                fg = np.empty(cap)
                d2 = np.zeros(cap)
            k = 0
            kinds_or = 0
            for s in range(ns):
                shx = seg_sx[s]
                shy = seg_sy[s]
                for b in range(seg_lo[s], seg_hi[s]):
                    # x_b + shift, the same rounding as x_a - (x_b + shift) in one expression
                    cx[k] = sx[b] + shx
                    cy[k] = sy[b] + shy
                    cb[k] = b
                    kinds_or |= skind[b]
                    k += 1
            all_fluid = kinds_or == FLUID
        is_fluid_a = kind_a == FLUID
        xa = sx[a]
        ya = sy[a]

        # pass 1: neighbours, 0 < r^2 < support^2 (r = 0 is the particle itself), appended
        # without a branch; a BOUNDARY particle sees only the fluid
        m = 0
        if is_fluid_a:
            for k in range(ncand):
                rx = xa - cx[k]
                ry = ya - cy[k]
                r2 = rx * rx + ry * ry
                nbr[m] = cb[k]
                nrx[m] = rx
                nry[m] = ry
                nr2[m] = r2
                m += (r2 < support2) & (r2 != 0.0)
        else:
            for k in range(ncand):
                rx = xa - cx[k]
                ry = ya - cy[k]
                r2 = rx * rx + ry * ry
                b = cb[k]
                nbr[m] = b
                nrx[m] = rx
                nry[m] = ry
                nr2[m] = r2
                m += (r2 < support2) & (r2 != 0.0) & (skind[b] == FLUID)

        # pass 2: F = (1/r) dW/dr and, for Eqs. (8)-(9), d2W/dr2; one loop per kernel
        # (paper Eqs. (10)-(13)) with the code a literal, so each loop is branch-free
        if kernel_code == 3:
            for j in range(m):
                fg[j] = norm_f * grad_factor(3, np.sqrt(nr2[j]) * inv_h)
        elif kernel_code == 2:
            for j in range(m):
                fg[j] = norm_f * grad_factor(2, np.sqrt(nr2[j]) * inv_h)
        elif kernel_code == 1:
            for j in range(m):
                fg[j] = norm_f * grad_factor(1, np.sqrt(nr2[j]) * inv_h)
        else:
            for j in range(m):
                fg[j] = norm_f * grad_factor(0, np.sqrt(nr2[j]) * inv_h)
        if need_d2:
            for j in range(m):
                d2[j] = norm_d2 * shape(kernel_code, np.sqrt(nr2[j]) * inv_h)[2]

        # pass 3: Eq. (1) and Eq. (2)
        vxa = svx[a]
        vya = svy[a]
        rho_a = srho[a]
        pa_term = sp_over_rho2[a]
        mu_over_rho_a = mu / rho_a
        sum_div = 0.0
        apx = 0.0
        apy = 0.0
        avx = 0.0
        avy = 0.0
        r2min = np.inf
        if is_fluid_a and all_fluid:
            # all neighbours FLUID: no per-pair tests of kind
            for j in range(m):
                b = nbr[j]
                rx = nrx[j]
                ry = nry[j]
                r2 = nr2[j]
                f_grad = fg[j]
                gx = f_grad * rx
                gy = f_grad * ry
                m_b = smass[b]
                vx = vxa - svx[b]
                vy = vya - svy[b]
                vol_b = svol[b]
                sum_div += vol_b * (vx * gx + vy * gy)
                pcoef = m_b * (pa_term + sp_over_rho2[b])
                apx -= pcoef * gx
                apy -= pcoef * gy
                r2min = min(r2min, r2)
                dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, srho[b], mu, mu_over_rho_a,
                                        vx, vy, rx, ry, r2, f_grad, d2[j])
                avx += dvx
                avy += dvy
        else:
            for j in range(m):
                b = nbr[j]
                rx = nrx[j]
                ry = nry[j]
                r2 = nr2[j]
                f_grad = fg[j]
                kind_b = skind[b]
                gx = f_grad * rx
                gy = f_grad * ry
                m_b = smass[b]
                vx = vxa - svx[b]
                vy = vya - svy[b]
                vol_b = svol[b]
                sum_div += vol_b * (vx * gx + vy * gy)
                pcoef = m_b * (pa_term + sp_over_rho2[b])
                apx -= pcoef * gx
                apy -= pcoef * gy
                if kind_b == BOUNDARY or not is_fluid_a:
                    if is_fluid_a:
                        d_wall = sdepth[b]
                        d_fluid = rx * snx[b] + ry * sny[b] - d_wall
                    else:
                        d_wall = sdepth[a]
                        d_fluid = -(rx * snx[a] + ry * sny[a]) - d_wall
                    beta = beta_max
                    if d_fluid > 0.0:
                        beta = min(beta_max, 1.0 + d_wall / d_fluid)
                    vx *= beta
                    vy *= beta
                elif kind_b == FLUID and r2 < r2min:
                    r2min = r2
                dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, srho[b], mu, mu_over_rho_a,
                                        vx, vy, rx, ry, r2, f_grad, d2[j])
                avx += dvx
                avy += dvy
        drho[a] = rho_a * sum_div
        acc_p[a, 0] = apx
        acc_p[a, 1] = apy
        acc_v[a, 0] = avx
        acc_v[a, 1] = avy
        min_r2[a] = r2min


@nb.njit(cache=True, parallel=True)
def pair_sums(sx, sy, svx, svy, srho, sp_over_rho2, svol, smass, skind, snx, sny, sdepth, cell_start,
              cell_sorted, ncell, reach, periodic, box_len, kernel_code, visc_code, h, support, mu, beta_max):
    """Continuity, paper Eq. (1), and momentum, paper Eq. (2), for every particle in cell order.

    The leading arguments are the cell-ordered fields from ``gather_sorted``.  Cells are at least
    support / reach wide, so the neighbours of a particle lie within ``reach`` cells in each
    direction.

    Returns (acc_p, acc_v, drho, min_r2): pressure and viscous accelerations, d rho / dt, and the
    smallest squared distance from each fluid particle to another fluid particle (a clumping
    measure).  INFLOW/OUTFLOW rows are zero.

    No-slip at BOUNDARY particles: for the viscous term only, the relative velocity of fluid a and
    boundary b is beta (v_a - v_b) with beta = min(beta_max, 1 + d_b / d_a), d_b the depth of b
    below the surface and d_a the distance of a above the tangent plane through b's surface point
    (Morris et al. 1997, Takeda et al. 1994; paper Section 2.4.1).

    The parallel loop runs over blocks of particles and only calls ``_pair_block``: the loop
    body the parallel compiler must analyse stays tiny, which keeps the first compile short.
    """
    n = sx.shape[0]
    acc_p = np.zeros((n, 2))
    acc_v = np.zeros((n, 2))
    drho = np.zeros(n)
    min_r2 = np.full(n, np.inf)
    nblock = (n + BLOCK - 1) // BLOCK
    for blk in nb.prange(nblock):
        _pair_block(blk * BLOCK, min(n, (blk + 1) * BLOCK), sx, sy, svx, svy, srho, sp_over_rho2, svol, smass,
                    skind, snx, sny, sdepth, cell_start, cell_sorted, ncell, reach, periodic, box_len,
                    kernel_code, visc_code, h, support, mu, beta_max, acc_p, acc_v, drho, min_r2)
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
