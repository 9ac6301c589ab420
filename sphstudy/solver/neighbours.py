"""Where the pair loops (sphstudy.solver.numba.step, and sphstudy.solver.cuda.sph on the GPU) find a particle's
neighbours: the candidate ranges of the cells around it, or the neighbour list a pass at the same positions kept
(``pair_sums``'s ``list_mode`` 2, of ``integrator=kdk_one_search``).

On the CPU they are inlined into the loop (``inline="always"``, at Numba's IR level), where a call to a compiled
function that takes arrays would update their reference counts at every call. Writing the lists stays written
out in the loop: inlined, the same code ran 20 % slower (60k particles, one thread)."""
from __future__ import annotations

import numba as nb
import numpy as np

from .cells import X, Y


@nb.njit(inline="always")
def read_list(a, blk, xa, ya, fields, skind, lst_b, lst_fg, lst_d2, lst_start, m, need_d2, per_x, per_y, lx, ly,
              cx, cy, cb, nbr, nr2, fg, d2):
    """Fill the pair loop's per-particle arrays (shifted neighbour positions cx, cy, index cb, nbr, r^2, F_ab
    and d2W/dr2) with the m kept neighbours of sorted particle a at (xa, ya); x_ab is the minimum image
    across a periodic axis (a periodic length exceeds two supports, so that is the pair's own image).
    Returns the OR of the neighbours' kinds."""
    base = np.uint64(lst_start[a])
    kinds_or = 0
    for j in range(m):
        q = base + np.uint64(j)
        b = np.uint64(lst_b[blk, q])
        rx = xa - fields[b, X]
        ry = ya - fields[b, Y]
        if per_x:
            if rx > 0.5 * lx:
                rx -= lx
            elif rx < -0.5 * lx:
                rx += lx
        if per_y:
            if ry > 0.5 * ly:
                ry -= ly
            elif ry < -0.5 * ly:
                ry += ly
        cx[j] = xa - rx
        cy[j] = ya - ry
        cb[j] = b
        nbr[j] = j
        nr2[j] = rx * rx + ry * ry
        fg[j] = lst_fg[blk, q]
        kinds_or |= skind[b]
    if need_d2:
        for j in range(m):
            d2[j] = lst_d2[blk, base + np.uint64(j)]
    return kinds_or


def cell_row(ccx, ccy, oy, nx, ny, reach, per_x, per_y, lx, ly, cell_start):
    """The candidates in row ccy + oy of the 2 reach + 1 cells around cell (ccx, ccy) of an nx x ny grid, as
    sorted-index ranges: (usable, lo, hi, wrap, lo2, hi2, shift_x2, shift_y).  The cells of one row are
    contiguous in cell order, so the row is one range [lo, hi), or two where it wraps around a periodic x
    axis (the second, [lo2, hi2), shifted by shift_x2); shift_y is added to the candidates' y across a
    periodic y edge; a row off a closed edge is not usable.  Plain Python, compiled for the CPU's pair loop
    (``cell_segments``) and the GPU's (sphstudy.solver.cuda.sph)."""
    jy = ccy + oy
    shift_y = 0.0
    if jy < 0:
        if not per_y:
            return False, 0, 0, False, 0, 0, 0.0, 0.0
        jy += ny
        shift_y = -ly
    elif jy >= ny:
        if not per_y:
            return False, 0, 0, False, 0, 0, 0.0, 0.0
        jy -= ny
        shift_y = ly
    row = jy * nx
    lo1 = ccx - reach
    hi1 = ccx + reach
    wrap = False
    lo2 = 0
    hi2 = -1
    sh2 = 0.0
    if per_x:
        if lo1 < 0:
            wrap = True
            lo2 = lo1 + nx
            hi2 = nx - 1
            sh2 = -lx
            lo1 = 0
        elif hi1 >= nx:
            wrap = True
            lo2 = 0
            hi2 = hi1 - nx
            sh2 = lx
            hi1 = nx - 1
    else:
        lo1 = max(lo1, 0)
        hi1 = min(hi1, nx - 1)
    b_lo2 = 0
    b_hi2 = 0
    if wrap:
        b_lo2 = cell_start[row + lo2]
        b_hi2 = cell_start[row + hi2 + 1]
    return True, cell_start[row + lo1], cell_start[row + hi1 + 1], wrap, b_lo2, b_hi2, sh2, shift_y


_cell_row = nb.njit(inline="always")(cell_row)


@nb.njit(inline="always")
def cell_segments(c, nx, ny, reach, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi, seg_sx, seg_sy):
    """The candidate ranges of sorted particles in the (2 reach + 1)^2 cells around cell c, row by row
    (``cell_row``), into seg_lo, seg_hi (sorted-index bounds) and seg_sx, seg_sy (the shift added to a
    candidate's position across a periodic edge); returns their number.  Ranges come row by row, the
    unwrapped one first: the order of a plain loop over the cells, so the sums add up in that order."""
    ccy = c // nx
    ccx = c - ccy * nx
    ns = 0
    for oy in range(-reach, reach + 1):
        usable, lo, hi, wrap, lo2, hi2, sh2, shift_y = _cell_row(ccx, ccy, oy, nx, ny, reach, per_x, per_y, lx, ly,
                                                               cell_start)
        if not usable:
            continue
        seg_lo[ns] = lo
        seg_hi[ns] = hi
        seg_sx[ns] = 0.0
        seg_sy[ns] = shift_y
        ns += 1
        if wrap:
            seg_lo[ns] = lo2
            seg_hi[ns] = hi2
            seg_sx[ns] = sh2
            seg_sy[ns] = shift_y
            ns += 1
    return ns


@nb.njit(inline="always")
def cell_candidates(c, fields, nx, ny, reach, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi, seg_sx, seg_sy, cx, cy,
                    cb):
    """Copy the candidates of the cells around cell c (``cell_segments``) into cx, cy (positions, shifted across
    periodic edges) and cb (sorted index), in the order of the pair loop's sums; returns their number, or -1 where
    they do not fit the arrays (the caller grows them).  The shift's and the transport velocity's walks share it."""
    ns = cell_segments(c, nx, ny, reach, per_x, per_y, lx, ly, cell_start, seg_lo, seg_hi, seg_sx, seg_sy)
    ncand = 0
    for s in range(ns):
        ncand += seg_hi[s] - seg_lo[s]
    if ncand > cx.shape[0]:
        return -1
    k = np.uint64(0)
    for s in range(ns):
        for b in range(seg_lo[s], seg_hi[s]):
            cx[k] = fields[b, X] + seg_sx[s]
            cy[k] = fields[b, Y] + seg_sy[s]
            cb[k] = b
            k += np.uint64(1)
    return ncand


@nb.njit(inline="always")
def within_support(xa, ya, cx, cy, ncand, support2, nbr, nr2):
    """The candidates k with 0 < r^2 < support^2 from (xa, ya), appended to nbr (k) and nr2 (r^2) without a branch;
    returns their number."""
    m = 0
    for k in range(np.uint64(ncand)):
        rx = xa - cx[k]
        ry = ya - cy[k]
        r2 = rx * rx + ry * ry
        nbr[m] = k
        nr2[m] = r2
        m += (r2 < support2) & (r2 != 0.0)
    return m


@nb.njit(inline="always")
def within_pair_support(xa, ya, cx, cy, cb, skind, ncand, support2, fluid_only, nbr, nr2, first):
    """``within_support`` for the pair walks on one smoothing length: the candidates k with 0 < r^2 < support^2 and
    sorted index cb[k] >= ``first`` (unsigned; 0: all, a + 1: those after a, the walk that takes each pair once); with
    ``fluid_only`` the FLUID ones alone (kind 0).  Returns their number; a loop for each case, neither with a branch."""
    m = 0
    if fluid_only:
        for k in range(np.uint64(ncand)):
            rx = xa - cx[k]
            ry = ya - cy[k]
            r2 = rx * rx + ry * ry
            nbr[m] = k
            nr2[m] = r2
            m += (r2 < support2) & (r2 != 0.0) & (cb[k] >= first) & (skind[cb[k]] == 0)
    else:
        for k in range(np.uint64(ncand)):
            rx = xa - cx[k]
            ry = ya - cy[k]
            r2 = rx * rx + ry * ry
            nbr[m] = k
            nr2[m] = r2
            m += (r2 < support2) & (r2 != 0.0) & (cb[k] >= first)
    return m


@nb.njit(inline="always")
def within_mixed_support(xa, ya, ha, cx, cy, ch, cb, skind, ncand, kappa_q, fluid_only, nbr, nr2, nhs, first):
    """``within_support`` for smoothing lengths per particle (``ch``: the candidates'): the candidates k with
    0 < r^2 < (kappa h_ab)^2, h_ab = (h_a + h_b) / 2, written kappa_q (h_a + h_b)^2, and sorted index cb[k] >= ``first``
    (unsigned; 0: all, a + 1: those after a, the walk that takes each pair once); with ``fluid_only`` the FLUID ones
    alone (kind 0).  Returns their number.  As the uniform walk's: a loop for each case and unsigned indices, so that
    neither loop carries a branch or a negative-index check and both vectorise."""
    m = 0
    if fluid_only:
        for k in range(np.uint64(ncand)):
            rx = xa - cx[k]
            ry = ya - cy[k]
            r2 = rx * rx + ry * ry
            s_ab = ha + ch[k]
            nbr[m] = k
            nr2[m] = r2
            nhs[m] = s_ab
            m += (r2 < kappa_q * s_ab * s_ab) & (r2 != 0.0) & (cb[k] >= first) & (skind[cb[k]] == 0)
    else:
        for k in range(np.uint64(ncand)):
            rx = xa - cx[k]
            ry = ya - cy[k]
            r2 = rx * rx + ry * ry
            s_ab = ha + ch[k]
            nbr[m] = k
            nr2[m] = r2
            nhs[m] = s_ab
            m += (r2 < kappa_q * s_ab * s_ab) & (r2 != 0.0) & (cb[k] >= first)
    return m


@nb.njit(inline="always")
def segment_scratch(reach):
    """The arrays ``cell_segments`` fills (seg_lo, seg_hi, seg_sx, seg_sy): room for two ranges a row of cells."""
    nseg = 2 * (2 * reach + 1)
    return np.empty(nseg, dtype=np.int64), np.empty(nseg, dtype=np.int64), np.empty(nseg), np.empty(nseg)


@nb.njit(inline="always")
def candidate_scratch(room):
    """The arrays ``cell_candidates`` and ``within_support`` fill (cx, cy, cb, nbr, nr2), for ``room`` candidates; the
    indices unsigned, so that the loops they index carry no negative-index wraparound (as the pair loop's)."""
    return (np.empty(room), np.empty(room), np.empty(room, dtype=np.uint64), np.empty(room, dtype=np.uint64),
            np.empty(room))
