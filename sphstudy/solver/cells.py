"""The walk over a particle's neighbourhood in the cell grid, folded across periodic edges."""
from __future__ import annotations

import numba as nb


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
    nx, ny = ncell[0], ncell[1]
    cy = c // nx
    cx = c - cy * nx
    jy, sy, ok_y = periodic_cell(cy + oy, ny, box_len[1], periodic[1])
    jx, sx, ok_x = periodic_cell(cx + ox, nx, box_len[0], periodic[0])
    return jy * nx + jx, sx, sy, ok_x and ok_y
