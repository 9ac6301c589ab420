"""The compiled hot step: the SPH right-hand side summed over each particle's neighbours.

One set of compiled functions serves all kernel x viscosity x EOS combinations, selected by small
integer codes tested once per particle, outside the loops over its neighbours, and caches on disk.
Work is a gather: each particle sums over its neighbours into locals and writes its own entries
once, so results do not depend on the number of threads.  Per particle the pair work runs in three
short passes (neighbours inside the support, kernel gradients, then Eqs. (1) and (2)); why it is
laid out so, each point measured, is in docs/numerics.md ("The compiled step").

Particle kinds (sphstudy.registry): FLUID particles carry Eqs. (1) and (2); BOUNDARY particles
(walls, the cylinder) are fixed in place but carry Eq. (1) and Eq. (2) so that the force on the
body is the sum of m a over its particles (paper Section 2.4.1); INFLOW and OUTFLOW particles act
on the fluid but are not acted upon (paper Section 2.4.2, Federico et al. 2012).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..cells import MASS, P_RHO2, RHO, VOL, VX, VY, X, Y
from ..kernels import SIGMA, mixed_gradients, uniform_gradients
from ..neighbours import cell_segments, read_list, within_mixed_support, within_pair_support
from ..physics import viscous_pair, wall_pair_velocity

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4

#: fast-math without 'nnan'/'ninf' (min_r2 starts at +inf, so infinities must compare honestly)
#: and without 'afn': reassociation and contraction only, which is what lets the sums vectorise
FASTMATH = {"nsz", "arcp", "contract", "reassoc"}

#: particles per parallel work item; each item allocates its own scratch arrays once
BLOCK = 512

@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _pair_block(a0, a1, fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len,
                kernel_code, visc_code, h, support, sh, sreach, mu, beta_max, wall_code, delta_hc, density_only,
                grad_sorted, grad_out, renormalise, order, acc_p, acc_v, drho, min_r2, list_mode, lst_b, lst_fg,
                lst_d2, lst_start, lst_count, overflow):
    """Eqs. (1) and (2) for the sorted particles a0 <= a < a1 (one parallel work item); ``list_mode`` and the
    kept neighbour lists ``lst_*``: see ``pair_sums``.

    Everything that touches arrays is written out in this one function on purpose: a call to
    another compiled function that takes arrays increments and decrements their reference counts
    (atomic operations on counters shared by all threads), which cost more than the pair work
    and made two threads slower than one; and each layer of compiled functions that holds this
    loop generates its machine code again, which lengthens the first compile.  Only scalar
    functions (kernel shapes, viscous terms) are called; LLVM inlines them.  error_model="numpy"
    drops the division-by-zero checks (r = 0 never reaches a division: such pairs are not
    selected).
    """
    nx, ny = ncell[0], ncell[1]
    lx, ly = box_len[0], box_len[1]
    per_x, per_y = periodic[0], periodic[1]
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] / (h * h)
    norm_f = sigma * inv_h * inv_h
    support2 = support * support
    variable_h = sh.shape[0] > 0  # a smoothing length per particle: pairs reach kappa (h_a + h_b) / 2
    kappa_q = 0.25 * (support * inv_h) ** 2
    # a stored list carries d2W/dr2 for the full pass that will read it
    need_d2 = visc_code >= 2 and (not density_only or list_mode == 1)
    ublk = np.uint64(a0 // BLOCK)
    fill = 0
    nseg_max = 2 * (2 * reach + 1)
    # unsigned, so that the particle indices they bound need no negative-index wraparound
    seg_lo = np.empty(nseg_max, dtype=np.uint64)
    seg_hi = np.empty(nseg_max, dtype=np.uint64)
    seg_sx = np.empty(nseg_max)
    seg_sy = np.empty(nseg_max)
    cap = 128
    start = a0
    while start < a1:
        # Scratch arrays are (re)allocated only here, outside the particle loop: an array
        # variable reassigned inside a loop costs reference-count updates every iteration.
        # A cell with more than ``cap`` candidates ends the particle loop, which resumes at that
        # particle with arrays twice as long.
        # Candidates of the current cell, copied once per cell and shared by its particles:
        # shifted positions and sorted index (unsigned indices need no negative-index
        # wraparound code) ...
        cx = np.empty(cap)
        cy = np.empty(cap)
        cb = np.empty(cap, dtype=np.uint64)
        # ... and the neighbour list of the current particle: candidate index, r_ab^2, F_ab and
        # d2W/dr2.  x_ab and y_ab are recomputed from the candidate arrays where needed (the
        # same subtraction, so the same value): two stores fewer per candidate.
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
            kind_a = skind[a]
            if kind_a == INFLOW or kind_a == OUTFLOW:
                i = order[a]
                drho[i] = 0.0
                if not density_only:
                    acc_p[i, 0] = 0.0
                    acc_p[i, 1] = 0.0
                    acc_v[i, 0] = 0.0
                    acc_v[i, 1] = 0.0
                    min_r2[i] = np.inf
                continue
            if list_mode == 2:
                m = lst_count[a]
                if m > cap:
                    resume = a
                    break
                is_fluid_a = kind_a == FLUID
                xa = fields[a, X]
                ya = fields[a, Y]
                kinds_or = kind_a | read_list(a, ublk, xa, ya, fields, skind, lst_b, lst_fg, lst_d2, lst_start, m,
                                              need_d2, per_x, per_y, lx, ly, cx, cy, cb, nbr, nr2, fg, d2)
                all_fluid = kinds_or == FLUID
                cur = -1
            else:
                c = cell_sorted[a]
                reach_a = sreach[a] if variable_h else reach  # the cells this particle's pairs reach
                if c != cur or reach_a != cur_reach:
                    ns = cell_segments(c, nx, ny, reach_a, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi, seg_sx,
                                       seg_sy)
                    ncand = 0
                    for s in range(ns):
                        ncand += seg_hi[s] - seg_lo[s]
                    if ncand > cap:
                        resume = a
                        break
                    cur, cur_reach = c, reach_a
                    k = np.uint64(0)
                    kinds_or = 0
                    for s in range(ns):
                        shx = seg_sx[s]
                        shy = seg_sy[s]
                        for b in range(seg_lo[s], seg_hi[s]):
                            # x_b + shift, the same rounding as x_a - (x_b + shift) in one expression
                            cx[k] = fields[b, X] + shx
                            cy[k] = fields[b, Y] + shy
                            cb[k] = b
                            kinds_or |= skind[b]
                            k += np.uint64(1)
                    if variable_h:
                        for j in range(ncand):
                            ch[j] = sh[cb[j]]
                    all_fluid = kinds_or == FLUID
                is_fluid_a = kind_a == FLUID
                xa = fields[a, X]
                ya = fields[a, Y]

                # pass 1: neighbours, 0 < r^2 < support^2 (r = 0 is the particle itself), appended
                # without a branch; a BOUNDARY particle sees only the fluid
                m = 0
                ha = sh[a] if variable_h else h
                if variable_h:
                    m = within_mixed_support(xa, ya, ha, cx, cy, ch, cb, skind, ncand, kappa_q, not is_fluid_a, nbr,
                                             nr2, nhs, np.uint64(0))
                else:
                    m = within_pair_support(xa, ya, cx, cy, cb, skind, ncand, support2, not is_fluid_a, nbr, nr2,
                                            np.uint64(0))

                # pass 2: F = (1/r) dW/dr and, for Eqs. (8)-(9), d2W/dr2; one loop per kernel
                # (paper Eqs. (10)-(13); kernels.uniform_gradients), each branch-free and vectorised
                if variable_h:
                    mixed_gradients(kernel_code, nhs, nr2, m, need_d2, fg, d2)
                else:
                    uniform_gradients(kernel_code, nr2, m, need_d2, norm_f, inv_h, fg, d2)
                if list_mode == 1:
                    if fill + m <= lst_b.shape[1]:
                        lst_start[a] = fill
                        lst_count[a] = m
                        for j in range(m):
                            lst_b[ublk, fill + j] = cb[nbr[j]]
                            lst_fg[ublk, fill + j] = fg[j]
                        if need_d2:
                            for j in range(m):
                                lst_d2[ublk, fill + j] = d2[j]
                        fill += m
                    else:
                        overflow[ublk] = 1

            # pass 3: Eq. (1) and Eq. (2)
            vxa = fields[a, VX]
            vya = fields[a, VY]
            rho_a = fields[a, RHO]
            pa_term = fields[a, P_RHO2]
            mu_over_rho_a = mu / rho_a
            sum_div = 0.0
            sum_diff = 0.0
            apx = 0.0
            apy = 0.0
            avx = 0.0
            avy = 0.0
            r2min = np.inf
            if density_only:
                # Eq. (1) and the delta-SPH term alone (the density pass of kick-drift-kick); with
                # ``renormalise`` the term takes the renormalised density gradients of the last pass
                # (Antuono et al. 2010) and this pass sums the new ones
                gax = grad_sorted[a, 0]
                gay = grad_sorted[a, 1]
                m00 = 0.0
                m01 = 0.0
                m11 = 0.0
                g0 = 0.0
                g1 = 0.0
                # no wall near (all_near_fluid, invariant in the loop): the compiler drops the tests of kind
                all_near_fluid = is_fluid_a and all_fluid
                for j in range(m):
                    k = nbr[j]
                    b = cb[k]
                    f_grad = fg[j]
                    vol_b = fields[b, VOL]
                    rx = xa - cx[k]
                    ry = ya - cy[k]
                    sum_div += vol_b * f_grad * ((vxa - fields[b, VX]) * rx + (vya - fields[b, VY]) * ry)
                    if all_near_fluid or (is_fluid_a and skind[b] != BOUNDARY):
                        d_rho = fields[b, RHO] - rho_a
                        sum_diff += vol_b * (d_rho + 0.5 * ((gax + grad_sorted[b, 0]) * rx
                                                            + (gay + grad_sorted[b, 1]) * ry)) * f_grad
                        if renormalise:
                            c = vol_b * f_grad
                            m00 -= c * rx * rx
                            m01 -= c * rx * ry
                            m11 -= c * ry * ry
                            g0 += c * d_rho * rx
                            g1 += c * d_rho * ry
                if renormalise and is_fluid_a:
                    # <grad rho>_a = M^-1 sum_b V_b (rho_b - rho_a) grad_a W_ab, M = sum_b V_b grad_a W (x_b - x_a)
                    # (Randles & Libersky 1996); M is the identity for a full support
                    det = m00 * m11 - m01 * m01
                    if det > 1e-2:
                        grad_out[order[a], 0] = (m11 * g0 - m01 * g1) / det
                        grad_out[order[a], 1] = (m00 * g1 - m01 * g0) / det
                    else:
                        grad_out[order[a], 0] = g0
                        grad_out[order[a], 1] = g1
            elif is_fluid_a and all_fluid:
                # All neighbours FLUID: no per-pair tests of kind.  The Morris viscosity, the
                # paper's choice, gets a loop of its own; in it LLVM knows visc_code == 0 and
                # drops the other cases of viscous_pair, which also frees the registers the
                # loop needs (the generic loop keeps its accumulators on the stack).
                # min r^2 is a separate loop: a min is exact, so its order does not matter.
                for j in range(m):
                    r2min = min(r2min, nr2[j])
                if visc_code == 0:
                    for j in range(m):
                        k = nbr[j]
                        b = cb[k]
                        rx = xa - cx[k]
                        ry = ya - cy[k]
                        f_grad = fg[j]
                        gx = f_grad * rx
                        gy = f_grad * ry
                        m_b = fields[b, MASS]
                        vx = vxa - fields[b, VX]
                        vy = vya - fields[b, VY]
                        vol_b = fields[b, VOL]
                        sum_div += vol_b * (vx * gx + vy * gy)
                        pcoef = m_b * (pa_term + fields[b, P_RHO2])
                        apx -= pcoef * gx
                        apy -= pcoef * gy
                        dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, fields[b, RHO], mu,
                                                mu_over_rho_a, vx, vy, rx, ry, nr2[j], f_grad, 0.0)
                        avx += dvx
                        avy += dvy
                else:
                    for j in range(m):
                        k = nbr[j]
                        b = cb[k]
                        rx = xa - cx[k]
                        ry = ya - cy[k]
                        f_grad = fg[j]
                        gx = f_grad * rx
                        gy = f_grad * ry
                        m_b = fields[b, MASS]
                        vx = vxa - fields[b, VX]
                        vy = vya - fields[b, VY]
                        vol_b = fields[b, VOL]
                        sum_div += vol_b * (vx * gx + vy * gy)
                        pcoef = m_b * (pa_term + fields[b, P_RHO2])
                        apx -= pcoef * gx
                        apy -= pcoef * gy
                        dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, fields[b, RHO], mu,
                                                mu_over_rho_a, vx, vy, rx, ry, nr2[j], f_grad, d2[j])
                        avx += dvx
                        avy += dvy
                if delta_hc != 0.0:
                    # a loop of its own: in the loops above, even a zero-weighted sum let the cached build
                    # reorder the viscous sums (last-bit differences against a fresh compile)
                    for j in range(m):
                        b = cb[nbr[j]]
                        sum_diff += fields[b, VOL] * (fields[b, RHO] - rho_a) * fg[j]
            else:
                for j in range(m):
                    k = nbr[j]
                    b = cb[k]
                    rx = xa - cx[k]
                    ry = ya - cy[k]
                    r2 = nr2[j]
                    f_grad = fg[j]
                    kind_b = skind[b]
                    gx = f_grad * rx
                    gy = f_grad * ry
                    m_b = fields[b, MASS]
                    vx = vxa - fields[b, VX]
                    vy = vya - fields[b, VY]
                    vol_b = fields[b, VOL]
                    sum_div += vol_b * (vx * gx + vy * gy)
                    pcoef = m_b * (pa_term + fields[b, P_RHO2])
                    apx -= pcoef * gx
                    apy -= pcoef * gy
                    if kind_b == BOUNDARY or not is_fluid_a:
                        w = b if is_fluid_a else np.uint64(a)
                        vx, vy = wall_pair_velocity(wall_code, beta_max, is_fluid_a, wall[w, 0], wall[w, 1], wall[w, 2],
                                                    vx, vy, rx, ry, vxa if is_fluid_a else fields[b, VX],
                                                    vya if is_fluid_a else fields[b, VY])
                    else:
                        # delta-SPH diffusion between fluid-phase particles only (not across the wall)
                        sum_diff += vol_b * (fields[b, RHO] - rho_a) * f_grad
                        if kind_b == FLUID and r2 < r2min:
                            r2min = r2
                    dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, fields[b, RHO], mu, mu_over_rho_a,
                                            vx, vy, rx, ry, r2, f_grad, d2[j])
                    avx += dvx
                    avy += dvy
            i = order[a]
            # Eq. (1) plus the delta-SPH term delta h Cs sum_b 2 (rho_b - rho_a) (x_ba . grad_a W) / r^2 V_b
            # = -2 delta h Cs sum_b (rho_b - rho_a) F_ab V_b (Molteni & Colagrossi 2009); delta_hc = 0 is Eq. (1)
            # with per-particle h the diffusion takes the particle's own: delta h_a Cs
            drho[i] = rho_a * sum_div - 2.0 * (delta_hc * (sh[a] * inv_h) if variable_h else delta_hc) * sum_diff
            if not density_only:
                acc_p[i, 0] = apx
                acc_p[i, 1] = apy
                acc_v[i, 0] = avx
                acc_v[i, 1] = avy
                min_r2[i] = r2min
        if resume < 0:
            break
        start = resume
        cap = 2 * cap


@nb.njit(cache=True, parallel=True)
def pair_sums(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code,
              visc_code, h, support, sh, sreach, mu, beta_max, wall_code, delta_hc, density_only, grad_sorted, grad_out,
              renormalise, order, acc_p, acc_v, drho, min_r2, list_mode, lst_b, lst_fg, lst_d2, lst_start, lst_count,
              overflow):
    """Continuity, paper Eq. (1), and momentum, paper Eq. (2), for every live particle.

    The leading arguments are the cell-ordered fields from ``gather_sorted``; ``order`` is the
    particle index of each sorted particle (from ``build_cells``).  Cells are at least
    support / reach wide, so the neighbours of a particle lie within ``reach`` cells in each
    direction.

    Writes, in particle order (row order[k] for the k-th sorted particle; rows of DEAD particles
    are untouched), the pressure and viscous accelerations acc_p, acc_v, d rho / dt into drho,
    and into min_r2 the smallest squared distance from each fluid particle to another fluid
    particle (a clumping measure; +inf for the other kinds).  INFLOW/OUTFLOW rows are zero.

    No-slip at BOUNDARY particles: for the viscous term only, the relative velocity of fluid a and
    boundary b is beta (v_a - v_b) with beta = min(beta_max, 1 + d_b / d_a), d_b the depth of b
    below the surface and d_a the distance of a above the tangent plane through b's surface point
    (Morris et al. 1997, Takeda et al. 1994; paper Section 2.4.1), with ``wall_code`` 0.  With
    ``wall_code`` 1 (Adami, Hu & Adams 2012) the boundary rows of ``fields`` carry the extrapolated wall
    density and pressure (sphstudy.solver.walls) and ``wall[:, :2]`` the wall velocity of the viscous term;
    the continuity sum keeps the wall's own velocity.

    ``delta_hc`` = delta h Cs adds the delta-SPH density diffusion to Eq. (1) over the fluid-phase pairs
    (FLUID, INFLOW, OUTFLOW neighbours of a FLUID particle; Molteni & Colagrossi 2009, Fourtakas et al.
    2019 without gravity); 0 leaves Eq. (1) as printed.

    ``density_only`` evaluates d rho / dt alone and leaves the other outputs untouched: the density pass
    of kick-drift-kick, which needs the density at the new positions from the half-step velocity before
    it evaluates the pressure there (one pass for both would update density and velocity from each
    other's old values, an explicit Euler step for the acoustic waves, which grows them).  In that pass
    the delta-SPH term can take the renormalised form of Antuono et al. (2010), psi_ab = 2 [(rho_b - rho_a)
    - (<grad rho>_a + <grad rho>_b) . (x_b - x_a) / 2] (x_b - x_a) / r^2, which vanishes for a linear density
    field: ``grad_sorted`` holds the gradients (cell order; zeros give the Molteni-Colagrossi form) and,
    with ``renormalise``, the pass writes the new ones to ``grad_out`` (particle order).

    ``list_mode`` 1 keeps what the search and the kernel found, per block of ``BLOCK`` sorted particles:
    ``lst_b`` (sorted index), ``lst_fg`` (F_ab), ``lst_d2`` (d2W/dr2 where the viscosity needs it), each of
    shape (blocks, capacity), ``lst_start``, ``lst_count`` per sorted particle; a full block sets its
    ``overflow`` entry (the caller grows the room and repeats).  ``list_mode`` 2 sums over those lists, the
    fields gathered again in the same order (``integrator=kdk_one_search``); 0 takes empty lists.

    ``sh``, ``sreach`` (sphstudy.solver.cells.sorted_smoothing; ``reach`` their largest): a smoothing length per
    particle, each pair's kernel at h_ab = (h_a + h_b) / 2, antisymmetric (Vacondio et al. 2013); empty: all ``h``.

    The parallel loop runs over blocks of particles and only calls ``_pair_block``: the loop
    body the parallel compiler must analyse stays tiny, which keeps the first compile short.
    Writing the results straight to particle order saves a scatter pass (and its compile).
    """
    n = fields.shape[0]
    nblock = (n + BLOCK - 1) // BLOCK
    for blk in nb.prange(nblock):
        _pair_block(blk * BLOCK, min(n, (blk + 1) * BLOCK), fields, skind, wall, cell_start, cell_sorted, ncell,
                    reach, periodic, box_len, kernel_code, visc_code, h, support, sh, sreach, mu, beta_max, wall_code,
                    delta_hc, density_only, grad_sorted, grad_out, renormalise, order, acc_p, acc_v, drho,
                    min_r2, list_mode, lst_b, lst_fg, lst_d2, lst_start, lst_count, overflow)


