"""The numba engine's walk for the kernel-sum densities (the summation and Shepard filters, and the Shepard wall
density of ``body_density=fluid_average``; the rule is sphstudy.solver.filters.kernel_sum_density_row's, which the
CUDA engine runs per particle).

Walked as the pair loop walks (sphstudy.solver.numba.step): a block of sorted particles per work item, a cell's
candidates copied once, the neighbours appended without a branch, the kernel values in a loop of their own.  The
sums add in the row function's order, without reassociation, so both walks give the same bits.  Walked cell by
cell with the row function, one filter pass cost 3.3 pair passes at 20k particles on one thread: a fifth of the
paper scheme's step at one filter every 10 steps."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..cells import MASS, RHO, VOL, X, Y
from ..filters import BOUNDARY, FLUID
from ..kernels import SIGMA, shape
from ..neighbours import candidate_scratch, cell_candidates, segment_scratch
from .step import BLOCK


@nb.njit(cache=True, error_model="numpy")
def _density_block(a0, a1, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code,
                   h, support, order, rho_out, normalise, target_kind, source_kind):
    """The targets among the sorted particles a0 <= a < a1 (one work item); see ``kernel_sum_density``."""
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    support2 = support * support
    seg_lo, seg_hi, seg_sx, seg_sy = segment_scratch(reach)
    room = 256
    start = a0
    while start < a1:
        cx, cy, cb, nbr, nr2 = candidate_scratch(room)
        wk = np.empty(room)
        cur = -1
        ncand = 0
        resume = -1
        for a in range(start, a1):
            if skind[a] != target_kind:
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
            # the particle itself is a neighbour here (r = 0): the kernel sum includes W(0)
            m = 0
            if source_kind < 0:
                for k in range(ncand):
                    rx = xa - cx[k]
                    ry = ya - cy[k]
                    r2 = rx * rx + ry * ry
                    nbr[m] = k
                    nr2[m] = r2
                    m += r2 < support2
            else:
                for k in range(ncand):
                    rx = xa - cx[k]
                    ry = ya - cy[k]
                    r2 = rx * rx + ry * ry
                    nbr[m] = k
                    nr2[m] = r2
                    m += (r2 < support2) & (skind[cb[k]] == source_kind)
            # one loop per kernel, so that each is branch-free and vectorises (as the pair loop's pass 2)
            if kernel_code == 3:
                for j in range(m):
                    wk[j] = sigma * shape(kernel_code, math.sqrt(nr2[j]) * inv_h)[0]
            elif kernel_code == 2:
                for j in range(m):
                    wk[j] = sigma * shape(kernel_code, math.sqrt(nr2[j]) * inv_h)[0]
            elif kernel_code == 1:
                for j in range(m):
                    wk[j] = sigma * shape(kernel_code, math.sqrt(nr2[j]) * inv_h)[0]
            else:
                for j in range(m):
                    wk[j] = sigma * shape(kernel_code, math.sqrt(nr2[j]) * inv_h)[0]
            num = 0.0
            den = 0.0
            for j in range(m):
                b = cb[nbr[j]]
                num += fields[b, MASS] * wk[j]
                den += fields[b, VOL] * wk[j]
            if normalise:
                rho_out[order[a]] = num / den if den > 0.0 else fields[a, RHO]
            else:
                rho_out[order[a]] = num
        if resume < 0:
            break
        start = resume
        room *= 2


@nb.njit(cache=True, parallel=True)
def kernel_sum_density(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                       support, order, rho_out, normalise=True, target_kind=FLUID, source_kind=-1):
    """Density of every ``target_kind`` particle from a kernel sum over its neighbours of ``source_kind`` (-1: every
    live kind, the particle itself included), written to ``rho_out`` in particle order: the Shepard-normalised
    average sum_b m_b W_ab / sum_b V_b W_ab (Colagrossi and Landrini 2003) with ``normalise``, else the plain
    summation sum_b m_b W_ab (Monaghan 1992); a normalised target with no source in its support keeps its density
    (sphstudy.solver.filters).  ``fields``/``skind`` are the cell-ordered arrays of gather_sorted."""
    n = fields.shape[0]
    for blk in nb.prange((n + BLOCK - 1) // BLOCK):
        _density_block(blk * BLOCK, min(n, (blk + 1) * BLOCK), fields, skind, cell_start, cell_sorted, ncell[0],
                       ncell[1], reach, periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h, support,
                       order, rho_out, normalise, target_kind, source_kind)


def boundary_fluid_average(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                           support, order, rho_out):
    """rho_b = sum_f m_f W_bf / sum_f (m_f / rho_f) W_bf over the FLUID neighbours f of each BOUNDARY particle b,
    written to ``rho_out`` in particle order (Shepard 1968; the wall value of Adami et al. 2012, J. Comput. Phys.
    231, Eq. (27) with p replaced by rho through the linear EOS and no body acceleration; why:
    sphstudy.solver.filters.BODY_DENSITY).  A boundary particle with no fluid within its support keeps its
    density."""
    kernel_sum_density(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                       support, order, rho_out, True, BOUNDARY, FLUID)
