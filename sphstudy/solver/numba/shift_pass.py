"""The numba engine's walk for the delta+-SPH shift of ``regularisation=shift`` (the physics: the pair weight and
the per-particle result of sphstudy.solver.shifting, which the CUDA engine's walk calls too).

Laid out as the pair loop is (sphstudy.solver.numba.step): a block of sorted particles per work item, the
candidates of the current cell copied once and shared by its particles, then per particle three short loops
(neighbours inside the support appended without a branch, the kernel values one loop per kernel so that each
vectorises, the sums).  A walk cell by cell calling the shared row function per particle
(sphstudy.solver.shifting.delta_plus_shift_row, the CUDA form) cost 3.4 times a pair pass at 20k particles on one
thread, more than both pair passes of the step together."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..cells import MASS, RHO, VOL, VX, VY, X, Y
from ..kernels import SIGMA, shape
from ..neighbours import candidate_scratch, cell_candidates, segment_scratch, within_support
from ..shifting import BOUNDARY_KIND, FLUID, INFLOW, OUTFLOW, remove_shift_mean, shift_result, shift_weight
from .step import BLOCK, FASTMATH


@nb.njit(inline="always")
def _own_h_shapes(kernel_code, inv_ha, sigma_a, nr2, m, wf, fg):
    """The shape f(q) (into wf) and (1/r) dW/dr (into fg) of m neighbours at the particle's own h (1 / inv_ha)."""
    for j in range(m):
        q = math.sqrt(nr2[j]) * inv_ha
        f, d1, _d2 = shape(kernel_code, q)
        wf[j] = f
        fg[j] = sigma_a * inv_ha * inv_ha * d1 / q


@nb.njit(inline="always")
def _keep_weights(a, m, variable_h, all_fluid, wf, nbr, cb, cvol, skind, kept_w, kept_b, kept_m, kept_beside,
                  order):
    """Keep sorted particle a's weights V_b W(r_ab, h_a) (the kernel's shape, without its normalisation: the same
    numbers in every row, so they cancel) and neighbours for its mean, or -m in ``kept_m`` where its ``m`` neighbours
    overflow the kept width; in ``kept_beside`` (particle order) the bits 1 where an INFLOW particle is within its
    support, 2 where an OUTFLOW one is, 4 where a wall (BOUNDARY) one is."""
    beside = 0
    for j in range(0 if all_fluid else m):
        kind_b = skind[cb[nbr[j]]]
        beside |= (1 if kind_b == INFLOW else 0) | (2 if kind_b == OUTFLOW else 0) | (
            4 if kind_b == BOUNDARY_KIND else 0)
    kept_beside[order[a]] = beside
    if m > kept_w.shape[1]:
        kept_m[a] = -m
        return
    kept_m[a] = m
    for j in range(m):
        k = nbr[j]
        b = cb[k]
        f = kept_w[a, j] if variable_h else wf[j]
        # all_fluid first: in an all-FLUID cell the neighbour's kind is not read
        kept_w[a, j] = f * (cvol[k] if all_fluid or skind[b] == FLUID else 0.0)
        kept_b[a, j] = b


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _shift_block(a0, a1, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                 kernel_code, h, support, sh, sreach, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift,
                 out_drho, out_dvel, kept_w, kept_b, kept_m, kept_beside):
    """The shift of the FLUID particles a0 <= a < a1 of cell order (one work item); see ``delta_plus_shift``."""
    keep = kept_m.shape[0] > 0
    width = kept_w.shape[1]
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    norm_f = sigma * inv_h * inv_h
    support2 = support * support
    variable_h = sh.shape[0] > 0  # per-particle h: each particle's kernel at its own h (gather)
    kappa_q = 0.25 * (support * inv_h) ** 2
    seg_lo, seg_hi, seg_sx, seg_sy = segment_scratch(reach)
    room = 256
    start = a0
    while start < a1:
        # scratch arrays are (re)allocated only here: a cell with more candidates than ``room`` ends the particle
        # loop, which resumes at that particle with arrays twice as long
        cx, cy, cb, nbr, nr2 = candidate_scratch(room)
        wf = np.empty(room)
        fg = np.empty(room)
        cvol = np.empty(room)  # the candidates' volumes, copied with them: one small array for both sums below
        cur = -1
        cur_reach = -1
        ncand = 0
        all_fluid = False
        resume = -1
        for a in range(start, a1):
            if skind[a] != FLUID:
                continue
            c = cell_sorted[a]
            reach_a = sreach[a] if variable_h else reach
            if c != cur or reach_a != cur_reach:
                ncand = cell_candidates(c, fields, nx, ny, reach_a, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi,
                                        seg_sx, seg_sy, cx, cy, cb)
                if ncand < 0:
                    resume = a
                    break
                cur = c
                cur_reach = reach_a
                # all FLUID (most cells): the loops over the neighbours' kinds have nothing to find
                kinds_or = 0
                for k in range(np.uint64(ncand)):
                    kinds_or |= skind[cb[k]]
                    cvol[k] = fields[cb[k], VOL]
                all_fluid = kinds_or == FLUID
            xa = fields[a, X]
            ya = fields[a, Y]
            h_a = sh[a] if variable_h else h
            if variable_h:
                # the particle's own kernel, W(r, h_a): a lattice whose h varies across it (the refinement's blend)
                # still sums to no shift, where W(r, h_ab) leans toward the larger h and drifts the fluid along it
                m = within_support(xa, ya, cx, cy, ncand, 4.0 * kappa_q * h_a * h_a, nbr, nr2)
                inv_ha = 1.0 / h_a
                sigma_a = SIGMA[kernel_code, 1] * inv_ha * inv_ha
                # one loop per kernel, as below: the raw shape into wf, then the kept copy and the normalisation
                if kernel_code == 3:
                    _own_h_shapes(3, inv_ha, sigma_a, nr2, m, wf, fg)
                elif kernel_code == 2:
                    _own_h_shapes(2, inv_ha, sigma_a, nr2, m, wf, fg)
                else:
                    _own_h_shapes(kernel_code, inv_ha, sigma_a, nr2, m, wf, fg)
                if keep and m <= width:
                    for j in range(m):
                        kept_w[a, j] = wf[j]
                for j in range(m):
                    wf[j] = sigma_a * wf[j]
            else:
                m = within_support(xa, ya, cx, cy, ncand, support2, nbr, nr2)
            # W and (1/r) dW/dr, one loop per kernel (as the pair loop's pass 2)
            if variable_h:
                pass
            elif kernel_code == 3:
                for j in range(m):
                    q = math.sqrt(nr2[j]) * inv_h
                    f, d1, _d2 = shape(kernel_code, q)
                    wf[j] = f
                    fg[j] = norm_f * d1 / q
            elif kernel_code == 2:
                for j in range(m):
                    q = math.sqrt(nr2[j]) * inv_h
                    f, d1, _d2 = shape(kernel_code, q)
                    wf[j] = f
                    fg[j] = norm_f * d1 / q
            else:
                for j in range(m):
                    q = math.sqrt(nr2[j]) * inv_h
                    f, d1, _d2 = shape(kernel_code, q)
                    wf[j] = f
                    fg[j] = norm_f * d1 / q
            if keep:
                _keep_weights(a, m, variable_h, all_fluid, wf, nbr, cb, cvol, skind, kept_w, kept_b, kept_m,
                              kept_beside, order)
            if variable_h:
                sigma_a = SIGMA[kernel_code, 1] / (h_a * h_a)
                w0 = sigma_a * shape(kernel_code, math.sqrt(fields[a, MASS] / rho0) / h_a)[0]
                sigma_w = 1.0
            else:
                w0 = sigma * shape(kernel_code, math.sqrt(fields[a, MASS] / rho0) * inv_h)[0]
                sigma_w = sigma
            inv_w0 = 1.0 / w0 if w0 > 0.0 else 0.0
            sx_sum = 0.0
            sy_sum = 0.0
            for j in range(m):
                k = nbr[j]
                weight = shift_weight(wf[j], fg[j], cvol[k], sigma_w, inv_w0, r_clump)
                sx_sum += weight * (xa - cx[k])
                sy_sum += weight * (ya - cy[k])
            near_in = False
            near_out = False
            wall_r2 = math.inf
            wnx = 0.0
            wny = 0.0
            for j in range(0 if all_fluid else m):
                b = cb[nbr[j]]
                kind_b = skind[b]
                if kind_b == INFLOW:
                    near_in = True
                elif kind_b == OUTFLOW:
                    near_out = True
                elif kind_b != FLUID and nr2[j] < wall_r2:
                    wall_r2 = nr2[j]
                    wnx = wall[b, 0]
                    wny = wall[b, 1]
            m00 = m01 = m11 = grx = gry = gux = guy = gvx = gvy = 0.0
            if taylor:
                rho_a = fields[a, RHO]
                vxa = fields[a, VX]
                vya = fields[a, VY]
                for j in range(m):
                    k = nbr[j]
                    b = cb[k]
                    if skind[b] == BOUNDARY_KIND:
                        continue
                    rx = xa - cx[k]
                    ry = ya - cy[k]
                    cw = fields[b, VOL] * fg[j]
                    m00 -= cw * rx * rx
                    m01 -= cw * rx * ry
                    m11 -= cw * ry * ry
                    d_rho = fields[b, RHO] - rho_a
                    d_u = fields[b, VX] - vxa
                    d_v = fields[b, VY] - vya
                    grx += cw * d_rho * rx
                    gry += cw * d_rho * ry
                    gux += cw * d_u * rx
                    guy += cw * d_u * ry
                    gvx += cw * d_v * rx
                    gvy += cw * d_v * ry
            # D and the cap scale with the particle's own h (Sun et al. 2017: D = C h |u|max dt)
            scale = h_a * inv_h if variable_h else 1.0
            dx, dy, d_rho, d_u, d_v = shift_result(sx_sum, sy_sum, coef_d * scale,
                                                   wall_r2 < math.inf and wall_rule == 1, wnx, wny, near_in, near_out,
                                                   cap * scale, taylor, m00, m01, m11, grx, gry, gux, guy, gvx, gvy)
            i = order[a]
            out_shift[i, 0] = dx
            out_shift[i, 1] = dy
            out_drho[i] = d_rho
            out_dvel[i, 0] = d_u
            out_dvel[i, 1] = d_v
        if resume < 0:
            break
        start = resume
        room *= 2


@nb.njit(cache=True, parallel=True)
def delta_plus_shift(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                     support, sh, sreach, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift, out_drho,
                     out_dvel, kept_w, kept_b, kept_m, kept_beside):
    """The delta+-SPH shift of ``regularisation=shift`` for every FLUID particle, written to ``out_shift`` (and, with
    ``taylor``, ``out_drho`` and ``out_dvel``) in particle order: the formula of
    sphstudy.solver.shifting.delta_plus_shift_row (Sun, Colagrossi, Marrone & Zhang 2017, Eq. (31)), walked by
    blocks of sorted particles.  Rows of other kinds are left as they are.  With per-particle smoothing lengths
    (``sh``, ``sreach`` of sphstudy.solver.cells.sorted_smoothing; ``reach`` their largest) each particle sums with
    its own kernel, W(r, h_a), and its W(dx_a), D and cap take its own h.  With ``kept_m`` one row per sorted particle
    (empty: nothing kept) the walk keeps each particle's mean weights for ``shift_less_mean`` (``KeptWeights``)."""
    n = fields.shape[0]
    for blk in nb.prange((n + BLOCK - 1) // BLOCK):
        _shift_block(blk * BLOCK, min(n, (blk + 1) * BLOCK), fields, skind, wall, cell_start, cell_sorted, ncell[0],
                     ncell[1], reach, periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h, support,
                     sh, sreach, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift, out_drho, out_dvel,
                     kept_w, kept_b, kept_m, kept_beside)




@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def kept_mean(fields, skind, kernel_code, order, sorted_shift, kept_w, kept_b, kept_m, out_mean):
    """<dr>_a = sum_b V_b W(r_ab, h_a) dr_b / sum_b V_b W(r_ab, h_a) of each FLUID sorted particle a, from
    ``sorted_shift`` (cell order) into ``out_mean`` (particle order), over the weights and neighbours that
    ``delta_plus_shift`` kept (``kept_m`` >= 0 on every FLUID row): the mean without a walk of its own."""
    n = fields.shape[0]
    w_zero = shape(kernel_code, 0.0)[0]
    for a in nb.prange(n):
        if skind[a] != FLUID:
            continue
        w_self = fields[a, VOL] * w_zero
        sum_w = w_self
        sum_x = w_self * sorted_shift[a, 0]
        sum_y = w_self * sorted_shift[a, 1]
        for j in range(kept_m[a]):
            w = kept_w[a, j]
            b = kept_b[a, j]
            sum_w += w
            sum_x += w * sorted_shift[b, 0]
            sum_y += w * sorted_shift[b, 1]
        i = order[a]
        out_mean[i, 0] = sum_x / sum_w
        out_mean[i, 1] = sum_y / sum_w


class KeptWeights:
    """The shift walk's neighbour weights, kept for the shift's mean (``numerics.shift_mean=removed``) so that the
    mean is a sum over them instead of a second walk: ``width`` weights per sorted particle, grown to the largest
    neighbour count (with an eighth to spare) whenever a walk overflows it (``shift_walk``)."""

    def __init__(self):
        self.w = np.zeros((0, 0))
        self.b = np.zeros((0, 0), dtype=np.int32)
        self.m = np.zeros(0, dtype=np.int64)
        self.beside = np.zeros(0)

    def arrays(self, n: int, rows: int) -> tuple:
        """(kept_w, kept_b, kept_m, kept_beside) for a walk of n sorted particles (``delta_plus_shift``) of a
        particle array of ``rows`` rows (the beside bits are kept in particle order)."""
        if self.m.shape[0] < n:  # room for a quarter more, as Particles.ensure_capacity, so growth reallocates rarely
            size, width = n + n // 4, self.w.shape[1]
            self.w, self.b = np.zeros((size, width)), np.zeros((size, width), dtype=np.int32)
            self.m = np.zeros(size, dtype=np.int64)
        if self.beside.shape[0] < rows:
            self.beside = np.zeros(rows + rows // 4)
        self.m[:n] = 0
        return self.w[:n], self.b[:n], self.m[:n], self.beside[:rows]

    def overflowed(self, n: int) -> bool:
        """Whether the last walk of n sorted particles overflowed the width; if so the width grows for the next."""
        least = int(self.m[:n].min()) if n else 0
        if least >= 0:
            return False
        width = -least + max(-least // 8, 4)
        self.w = np.zeros((self.m.shape[0], width))
        self.b = np.zeros((self.m.shape[0], width), dtype=np.int32)
        return True


#: what ``delta_plus_shift`` keeps when no mean follows
NOTHING_KEPT = (np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int32), np.zeros(0, dtype=np.int64), np.zeros(0))


def shift_walk(args: tuple, kept: KeptWeights | None, n: int, rows: int) -> None:
    """``delta_plus_shift(*args, ...)`` over n sorted particles of ``rows`` rows, keeping the mean's weights in
    ``kept`` (None: nothing kept).  A walk whose neighbours overflow the kept width is walked again on the grown
    width, so that the mean always comes from kept weights and a resumed run ends bit for bit where the whole one
    does."""
    while True:
        delta_plus_shift(*args, *(kept.arrays(n, rows) if kept is not None else NOTHING_KEPT))
        if kept is None or not kept.overflowed(n):
            return


def shift_less_mean(fields, skind, kernel_code, order, shift, fluid, caps, kept: KeptWeights) -> None:
    """``numerics.shift_mean=removed``: the shift ``shift`` (particle order) of the rows where ``fluid``, less its
    Shepard average <dr>_a = sum_b V_b W(r_ab, h_a) dr_b / sum_b V_b W(r_ab, h_a) over the FLUID neighbours b (a
    included; Shepard 1968) from the weights the shift's walk ``kept`` (``kept_mean``), with the shift's rules beside
    the buffers and its cap ``caps`` (one per particle row) applied again (sphstudy.solver.shifting.
    remove_shift_mean)."""
    n = fields.shape[0]
    mean = np.zeros_like(shift)
    kept_mean(fields, skind, kernel_code, order, shift[order], kept.w[:n], kept.b[:n], kept.m[:n], mean)
    remove_shift_mean(shift, mean, kept.beside[: shift.shape[0]], fluid, caps)
