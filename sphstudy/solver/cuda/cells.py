"""The CUDA backend's data movement on the device: prefix sums, the cell list by sort, the gather into cell
order, row compaction and the block reductions (numba-cuda kernels; sphstudy.solver.cuda.backend).

The cell list is the CPU backend's (sphstudy.solver.cells.build_cells) built in parallel: the particles are
counted into cells with atomics, an exclusive prefix sum of the counts gives each cell's first slot, the
particles are placed with atomics and each cell's few entries are then sorted by row.  The last step makes
the order within a cell ascending in row index, as the CPU's counting sort leaves it, so both backends sum
a particle's neighbours in the same order and a run does not depend on the order the atomics resolved in.
"""
from __future__ import annotations

import numpy as np
from numba import config, cuda, int64

from ..cells import MASS, P_RHO2, RHO, VOL, VX, VY, X, Y
from ..physics import pressure

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4

#: the simulator (NUMBA_ENABLE_CUDASIM=1) runs each CUDA thread as a Python thread and polls them all, so it
#: gets one thread per launch, which strides over every row; on a GPU a thread per row
SIMULATED = bool(config.ENABLE_CUDASIM)
#: threads per block of the per-row kernels
THREADS = 1 if SIMULATED else 128
#: threads of a prefix-sum block, and the values each thread adds up serially
SCAN_THREADS = 1 if SIMULATED else 256
SCAN_ITEMS = 4096 if SIMULATED else 8
SCAN_CHUNK = SCAN_THREADS * SCAN_ITEMS


def blocks(n: int, threads: int = THREADS) -> int:
    """Blocks of ``threads`` that cover n rows (the kernels stride, so the simulator's one block covers all)."""
    if SIMULATED:
        return 1
    return max((int(n) + threads - 1) // threads, 1)


@cuda.jit
def fill_int(values, value, n):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        values[i] = value


@cuda.jit
def _block_scan(values, length, out, block_sums):
    """Exclusive prefix sum of each chunk of SCAN_CHUNK values, and each chunk's total: every thread adds its
    SCAN_ITEMS values serially, the threads' totals are scanned in shared memory (Hillis & Steele 1986), and
    each thread writes its values' prefixes."""
    tmp = cuda.shared.array(SCAN_THREADS, int64)
    tid = cuda.threadIdx.x
    first = cuda.blockIdx.x * SCAN_CHUNK + tid * SCAN_ITEMS
    last = min(first + SCAN_ITEMS, length)
    own = 0
    for i in range(first, last):
        own += values[i]
    tmp[tid] = own
    cuda.syncthreads()
    offset = 1
    while offset < SCAN_THREADS:
        t = tmp[tid - offset] if tid >= offset else 0
        cuda.syncthreads()
        tmp[tid] += t
        cuda.syncthreads()
        offset *= 2
    running = tmp[tid] - own
    for i in range(first, last):
        v = values[i]
        out[i] = running
        running += v
    if tid == SCAN_THREADS - 1:
        block_sums[cuda.blockIdx.x] = tmp[tid]


@cuda.jit
def _add_block_offsets(out, length, offsets):
    for i in range(cuda.grid(1), length, cuda.gridsize(1)):
        out[i] += offsets[i // SCAN_CHUNK]


@cuda.jit
def _store_total(out, length, block_sums_scanned, last_block, last_sum):
    if cuda.grid(1) == 0:
        out[length] = block_sums_scanned[last_block] + last_sum[last_block]


class Scan:
    """Exclusive prefix sums of up to ``capacity`` int64 values on the device, out[i] = sum of values[:i] for
    i <= length (out[length] is the total); recursive over the chunks' totals, so any length takes
    O(log length) launches.  The scratch arrays of every level are allocated once."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        nblock = max((self.capacity + SCAN_CHUNK - 1) // SCAN_CHUNK, 1)
        self.sums = cuda.device_array(nblock, dtype=np.int64)
        self.scanned = cuda.device_array(nblock + 1, dtype=np.int64)
        self.inner = Scan(nblock) if nblock > 1 else None

    def __call__(self, values, length: int, out) -> None:
        nblock = max((int(length) + SCAN_CHUNK - 1) // SCAN_CHUNK, 1)
        _block_scan[nblock, SCAN_THREADS](values, length, out, self.sums)
        if nblock > 1:
            self.inner(self.sums, nblock, self.scanned)
            _add_block_offsets[blocks(length), THREADS](out, length, self.scanned)
        else:
            fill_int[1, 1](self.scanned, 0, 1)
        _store_total[1, 1](out, length, self.scanned, nblock - 1, self.sums)


@cuda.jit
def _count_cells(pos, kind, n, lo_x, lo_y, size_x, size_y, nx, ny, cell_of, counts):
    """The cell of every live row (clamped into the grid as build_cells does), counted per cell."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == DEAD:
            cell_of[i] = -1
            continue
        cx = min(max(int((pos[i, 0] - lo_x) / size_x), 0), nx - 1)
        cy = min(max(int((pos[i, 1] - lo_y) / size_y), 0), ny - 1)
        c = cy * nx + cx
        cell_of[i] = c
        cuda.atomic.add(counts, c, 1)


@cuda.jit
def _place(cell_of, n, cell_start, fill, order):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        c = cell_of[i]
        if c >= 0:
            order[cell_start[c] + cuda.atomic.add(fill, c, 1)] = i


@cuda.jit
def _sort_cells(cell_start, ncells, order):
    """Insertion sort of each cell's rows: ascending row order within a cell, as the CPU's counting sort."""
    for c in range(cuda.grid(1), ncells, cuda.gridsize(1)):
        lo = cell_start[c]
        hi = cell_start[c + 1]
        for k in range(lo + 1, hi):
            v = order[k]
            j = k - 1
            while j >= lo and order[j] > v:
                order[j + 1] = order[j]
                j -= 1
            order[j + 1] = v


@cuda.jit
def _gather(order, cell_of, cell_start, ncells, pos, vel, rho, mass, kind, normal, depth, eos_code, rho0, cs, p0,
            fields, skind, wall, cell_sorted):
    """The cell-ordered rows of sphstudy.solver.cells.gather_sorted, and the cell of each."""
    for k in range(cuda.grid(1), cell_start[ncells], cuda.gridsize(1)):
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
        cell_sorted[k] = cell_of[i]


class CellList:
    """Device arrays of the cell list and the cell-ordered fields (in ``real``), sized for ``capacity`` rows."""

    def __init__(self, capacity: int, ncell, lo, size, real=np.float64):
        self.real = real
        self.nx, self.ny = int(ncell[0]), int(ncell[1])
        self.ncells = self.nx * self.ny
        self.lo = (float(lo[0]), float(lo[1]))
        self.size = (float(size[0]), float(size[1]))
        self.counts = cuda.device_array(self.ncells, dtype=np.int64)
        self.fill = cuda.device_array(self.ncells, dtype=np.int64)
        self.cell_start = cuda.device_array(self.ncells + 1, dtype=np.int64)
        self.scan = Scan(self.ncells)
        self.resize(capacity)

    def resize(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self.cell_of = cuda.device_array(capacity, dtype=np.int64)
        self.order = cuda.device_array(capacity, dtype=np.int64)
        self.cell_sorted = cuda.device_array(capacity, dtype=np.int64)
        self.fields = cuda.device_array((capacity, 8), dtype=self.real)
        self.skind = cuda.device_array(capacity, dtype=np.int8)
        self.wall = cuda.device_array((capacity, 3), dtype=self.real)

    def build(self, d, n: int, eos_code: int, rho0: float, cs: float, p0: float) -> None:
        """Sort the live rows of the device particle arrays ``d`` into cells and gather their fields."""
        nc = self.ncells
        fill_int[blocks(nc), THREADS](self.counts, 0, nc)
        fill_int[blocks(nc), THREADS](self.fill, 0, nc)
        _count_cells[blocks(n), THREADS](d.pos, d.kind, n, self.lo[0], self.lo[1], self.size[0], self.size[1],
                                         self.nx, self.ny, self.cell_of, self.counts)
        self.scan(self.counts, nc, self.cell_start)
        _place[blocks(n), THREADS](self.cell_of, n, self.cell_start, self.fill, self.order)
        _sort_cells[blocks(nc), THREADS](self.cell_start, nc, self.order)
        _gather[blocks(n), THREADS](self.order, self.cell_of, self.cell_start, nc, d.pos, d.vel, d.rho, d.mass,
                                    d.kind, d.normal, d.depth, eos_code, rho0, cs, p0, self.fields, self.skind,
                                    self.wall, self.cell_sorted)


@cuda.jit
def gather_rows2(src, order, cell_start, ncells, dst):
    """dst[k] = src[order[k]] for the sorted rows (a per-particle vector into cell order)."""
    for k in range(cuda.grid(1), cell_start[ncells], cuda.gridsize(1)):
        i = order[k]
        dst[k, 0] = src[i, 0]
        dst[k, 1] = src[i, 1]


@cuda.jit
def keep_flags(kind, n, flags):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        flags[i] = 1 if kind[i] != DEAD else 0


@cuda.jit
def scatter_kept1(src, dst, flags, index, n):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if flags[i]:
            dst[index[i]] = src[i]


@cuda.jit
def scatter_kept2(src, dst, flags, index, n):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if flags[i]:
            j = index[i]
            for d in range(src.shape[1]):
                dst[j, d] = src[i, d]


@cuda.jit
def fill_rows1(values, start, stop, value):
    """values[start:stop] = value (the unused value of freed rows)."""
    for i in range(cuda.grid(1) + start, stop, cuda.gridsize(1)):
        values[i] = value


@cuda.jit
def fill_rows2(values, start, stop, value):
    for i in range(cuda.grid(1) + start, stop, cuda.gridsize(1)):
        for d in range(values.shape[1]):
            values[i, d] = value
