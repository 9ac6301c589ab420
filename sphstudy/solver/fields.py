"""Fields derived from a particle snapshot for viewing: the vorticity as an SPH velocity gradient."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .kernels import SIGMA, shape


@nb.njit(cache=True)
def _curl(pos, vel, vol, order, cell_start, ncx, ncy, lo_x, lo_y, cell, kernel_code, h, support):
    n = pos.shape[0]
    out = np.zeros(n)
    sigma = SIGMA[kernel_code, 1] / (h * h)
    support2 = support * support
    for a in range(n):
        cx = min(max(int((pos[a, 0] - lo_x) / cell), 0), ncx - 1)
        cy = min(max(int((pos[a, 1] - lo_y) / cell), 0), ncy - 1)
        dvdx = 0.0
        dudy = 0.0
        for jx in range(max(cx - 1, 0), min(cx + 2, ncx)):
            for jy in range(max(cy - 1, 0), min(cy + 2, ncy)):
                c = jx * ncy + jy
                for k in range(cell_start[c], cell_start[c + 1]):
                    b = order[k]
                    if b == a:
                        continue
                    dx = pos[a, 0] - pos[b, 0]
                    dy = pos[a, 1] - pos[b, 1]
                    r2 = dx * dx + dy * dy
                    if r2 >= support2 or r2 == 0.0:
                        continue
                    r = math.sqrt(r2)
                    dw = sigma * shape(kernel_code, r / h)[1] / h / r  # (1/r) dW/dr
                    dvdx += vol[b] * (vel[b, 1] - vel[a, 1]) * dw * dx
                    dudy += vol[b] * (vel[b, 0] - vel[a, 0]) * dw * dy
        out[a] = dvdx - dudy
    return out


def vorticity(pos, vel, rho, mass, kernel_code: int, h: float, support: float) -> np.ndarray:
    """omega = dv/dx - du/dy at each particle from the SPH gradient grad f_a = sum_b V_b (f_b - f_a) grad_a W_ab,
    V_b = m_b / rho_b (Monaghan 1992, Eq. (2.13)'s difference form), over the particles given (where the support
    is cut by a wall or an open edge the value is one-sided: for viewing, not for forces)."""
    pos = np.ascontiguousarray(pos, dtype=float)
    lo = pos.min(axis=0)
    ncx = max(int((pos[:, 0].max() - lo[0]) / support) + 1, 1)
    ncy = max(int((pos[:, 1].max() - lo[1]) / support) + 1, 1)
    ix = np.clip(((pos[:, 0] - lo[0]) / support).astype(np.int64), 0, ncx - 1)
    iy = np.clip(((pos[:, 1] - lo[1]) / support).astype(np.int64), 0, ncy - 1)
    key = ix * ncy + iy
    order = np.argsort(key, kind="stable")
    cell_start = np.searchsorted(key[order], np.arange(ncx * ncy + 1))
    return _curl(pos, np.ascontiguousarray(vel, dtype=float), np.asarray(mass, dtype=float) / np.asarray(rho),
                 order, cell_start, ncx, ncy, float(lo[0]), float(lo[1]), float(support), kernel_code, float(h),
                 float(support))
