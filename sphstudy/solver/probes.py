"""Field values at given points: Shepard-corrected kernel interpolation of the fluid particles' pressure and
velocity (the pressure probes of a run)."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .kernels import SIGMA, shape
from .physics import pressure

FLUID = 0


@nb.njit(cache=True)
def shepard_probe(points, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code, rho0, cs, p0):
    """Gauge pressure P(rho) - P(rho0) and velocity (u, v) at each point, as the Shepard-normalised kernel
    sums f(x) = sum_b f_b W(x - x_b) V_b / sum_b W(x - x_b) V_b over the FLUID particles b, V_b = m_b / rho_b
    (Shepard 1968; the zeroth-order consistent interpolant of SPH, e.g. Randles & Libersky 1996).  The
    normalisation makes a probe beside a wall or on a body's surface, where the support is half empty,
    read the fluid's value rather than a fraction of it.  NaN where no fluid particle is within the support.
    A loop over all particles per point: probes are few and read once per sample."""
    out = np.full((points.shape[0], 3), np.nan)
    p_ref = pressure(eos_code, rho0, rho0, cs, p0)
    sigma = SIGMA[kernel_code, 1] / (h * h)
    support2 = support * support
    for k in range(points.shape[0]):
        px, py = points[k, 0], points[k, 1]
        den = 0.0
        sp = 0.0
        su = 0.0
        sv = 0.0
        for i in range(n):
            if kind[i] != FLUID:
                continue
            dx = px - pos[i, 0]
            dy = py - pos[i, 1]
            r2 = dx * dx + dy * dy
            if r2 >= support2:
                continue
            w = sigma * shape(kernel_code, math.sqrt(r2) / h)[0] * mass[i] / rho[i]
            den += w
            sp += w * (pressure(eos_code, rho[i], rho0, cs, p0) - p_ref)
            su += w * vel[i, 0]
            sv += w * vel[i, 1]
        if den > 0.0:
            out[k, 0] = sp / den
            out[k, 1] = su / den
            out[k, 2] = sv / den
    return out
