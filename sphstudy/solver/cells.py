"""The cell grid: particles counting-sorted into cells, their fields gathered in cell order, and the
walk over a particle's neighbourhood folded across periodic edges."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .physics import pressure

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4

#: cells are support / CELL_REACH wide; 2 scans 5 x 5 cells, about 30% fewer candidate pairs than 3 x 3
CELL_REACH = 2


def cell_grid(length, periodic, support: float) -> np.ndarray:
    """Cells per axis of a box of ``length``: as many as fit support / CELL_REACH wide (at least one); a
    periodic axis must hold 2 CELL_REACH + 1 of them, so that no cell sees itself twice."""
    length = np.asarray(length, dtype=float)
    ncell = np.maximum(np.floor(length * CELL_REACH / support).astype(np.int64), 1)
    for d in range(2):
        if periodic[d] and ncell[d] < 2 * CELL_REACH + 1:
            raise ValueError(f"periodic axis {d} of length {length[d]} is shorter than"
                             f" {(2 * CELL_REACH + 1) / CELL_REACH} kernel supports ({support})")
    return ncell



@nb.njit(cache=True)
def periodic_cell(j, n, length, periodic):
    """Cell index j along an axis of n cells folded into the grid: (index, shift added to the
    neighbour's coordinate, usable).  Off a non-periodic edge the cell is not usable."""
    if 0 <= j < n:
        return j, 0.0, True
    if not periodic:
        return j, 0.0, False
    if j < 0:
        return j + n, -length, True
    return j - n, length, True


@nb.njit(cache=True)
def neighbour_cell(c, ox, oy, ncell, box_len, periodic):
    """The cell at offset (ox, oy) from cell c of the grid, folded across periodic edges: (cell index,
    x and y shifts added to a neighbour's coordinates, usable).  The walk over a particle's
    neighbourhood that the filter, the shift and the body-force sums share."""
    return grid_neighbour(c, ox, oy, ncell[0], ncell[1], box_len[0], box_len[1], periodic[0], periodic[1])


@nb.njit(cache=True)
def grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y):
    """``neighbour_cell`` with the grid as scalars: nx x ny cells over lengths lx, ly, periodic per axis (the
    form the CUDA kernels call)."""
    cy = c // nx
    cx = c - cy * nx
    jy, sy, ok_y = periodic_cell(cy + oy, ny, ly, per_y)
    jx, sx, ok_x = periodic_cell(cx + ox, nx, lx, per_x)
    return jy * nx + jx, sx, sy, ok_x and ok_y


@nb.njit(cache=True)
def _max_filter(values, nx, ny, width, periodic, stride, count):
    """The largest of ``values`` (an nx x ny grid, row-major) within ``width`` cells along one axis: ``stride`` 1 and
    ``count`` nx along x, nx and ny along y; a periodic axis folds."""
    out = np.zeros(nx * ny)
    for c in range(nx * ny):
        j = (c // stride) % count
        base = c - j * stride
        best = 0.0
        for o in range(-width, width + 1):
            k = j + o
            if periodic:
                k %= count
            elif k < 0 or k >= count:
                continue
            best = max(best, values[base + k * stride])
        out[c] = best
    return out


@nb.njit(cache=True)
def sorted_smoothing(order, cell_sorted, h, kappa, cell_size, h_max, ncell, periodic):
    """Per-particle smoothing lengths in cell order, and the reach of each particle's pairs in cells.  A pair's
    support is kappa (h_a + h_b) / 2 (sphstudy.solver.numba.step.pair_sums); b lies within the largest reach of any
    particle, R = ceil(kappa h_max / cell), so h_b is at most the largest h in the cells within R of a's cell, and a
    scans ceil(kappa (h_a + that) / 2 / cell) cells each way: far from the coarse particles a fine one scans its own
    few cells, not the coarse ones' many.  Returns (sh, sreach)."""
    n = order.shape[0]
    nx, ny = ncell[0], ncell[1]
    cell = min(cell_size[0], cell_size[1])
    sh = np.empty(n)
    cell_max = np.zeros(nx * ny)
    for k in range(n):
        ha = h[order[k]]
        sh[k] = ha
        cell_max[cell_sorted[k]] = max(cell_max[cell_sorted[k]], ha)
    big = int(math.ceil(kappa * h_max / cell * (1.0 - 1e-12)))
    # the largest h within ``big`` cells: a max filter, along x then along y, folded across periodic edges
    near = _max_filter(_max_filter(cell_max, nx, ny, big, periodic[0], 1, nx), nx, ny, big, periodic[1], nx, ny)
    sreach = np.empty(n, dtype=np.int64)
    for k in range(n):
        sreach[k] = int(math.ceil(0.5 * kappa * (sh[k] + near[cell_sorted[k]]) / cell * (1.0 - 1e-12)))
    return sh, sreach


#: columns of the cell-ordered field array made by gather_sorted
X, Y, VX, VY, RHO, P_RHO2, VOL, MASS = range(8)
NFIELD = 8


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


@nb.njit(cache=True)
def gather_sorted(order, pos, vel, rho, mass, kind, normal, depth, eos_code, rho0, cs, p0):
    """Copy the particle fields into cell order, for contiguous access in the pair loop,
    with the per-particle factors of the pair sums precomputed: P / rho^2 and the volume m / rho.

    Returns (fields, kind, wall), the leading arguments of ``pair_sums``: ``fields[k]`` holds
    (x, y, vx, vy, rho, P / rho^2, m / rho, m) of the k-th particle in cell order (columns X ...
    MASS), one 64-byte row, so a neighbour's data is one cache line and the pair loop needs one
    base pointer instead of eight (with eight separate arrays the loop ran out of registers);
    ``wall[k]`` holds (normal x, normal y, depth), read only next to BOUNDARY particles.

    Serial on purpose: the copy is bound by memory traffic (a second thread gained little) and
    a parallel function costs about a second more of first compile.
    """
    n = order.shape[0]
    fields = np.empty((n, NFIELD))
    skind = np.empty(n, dtype=np.int8)
    wall = np.empty((n, 3))
    for k in range(n):
        i = order[k]
        r = rho[i]
        fields[k, X] = pos[i, 0]
        fields[k, Y] = pos[i, 1]
        fields[k, VX] = vel[i, 0]
        fields[k, VY] = vel[i, 1]
        fields[k, RHO] = r
        fields[k, P_RHO2] = pressure(eos_code, r, rho0, cs, p0) / (r * r)
        fields[k, VOL] = mass[i] / r
        fields[k, MASS] = mass[i]
        skind[k] = kind[i]
        wall[k, 0] = normal[i, 0]
        wall[k, 1] = normal[i, 1]
        wall[k, 2] = depth[i]
    return fields, skind, wall
