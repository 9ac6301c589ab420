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
def _shepard_sums(px, py, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code, rho0, cs, p0):
    """sum_b W V_b and the W V_b-weighted sums of the gauge pressure P(rho_b) - P(rho0), u_b and v_b over the FLUID
    particles b within the support of (px, py)."""
    p_ref = pressure(eos_code, rho0, rho0, cs, p0)
    sigma = SIGMA[kernel_code, 1] / (h * h)
    support2 = support * support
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
    return den, sp, su, sv


@nb.njit(cache=True)
def shepard_probe(points, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code, rho0, cs, p0):
    """Gauge pressure P(rho) - P(rho0) and velocity (u, v) at each point, as the Shepard-normalised kernel
    sums f(x) = sum_b f_b W(x - x_b) V_b / sum_b W(x - x_b) V_b over the FLUID particles b, V_b = m_b / rho_b
    (Shepard 1968; the zeroth-order consistent interpolant of SPH, e.g. Randles & Libersky 1996).  The
    normalisation makes a probe beside a wall or on a body's surface, where the support is half empty,
    read the fluid's value rather than a fraction of it.  NaN where no fluid particle is within the support.
    A loop over all particles per point: probes are few and read once per sample."""
    out = np.full((points.shape[0], 3), np.nan)
    for k in range(points.shape[0]):
        den, sp, su, sv = _shepard_sums(points[k, 0], points[k, 1], pos, vel, rho, mass, kind, n, kernel_code, h,
                                        support, eos_code, rho0, cs, p0)
        if den > 0.0:
            out[k, 0] = sp / den
            out[k, 1] = su / den
            out[k, 2] = sv / den
    return out


@nb.njit(cache=True)
def linear_probe(points, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code, rho0, cs, p0):
    """Gauge pressure and velocity at each point from the linear moving-least-squares fit of the FLUID particles
    within the support: f(x_b) ~ a + g . (x_b - x) minimising sum_b W(x - x_b) V_b (f_b - a - g . (x_b - x))^2,
    f(x) = a (Lancaster & Salkauskas 1981; the first-order consistent interpolant of SPH, Belytschko, Krongauz,
    Dolbow & Gerlach 1998).  Exact for a linear field wherever the support holds three particles not on a line,
    so on a surface, where half the support is empty, it extrapolates the fluid's gradient to the point: the
    Shepard average (``shepard_probe``) reads the mean over the fluid's half instead, off by the normal gradient
    times about a third of the support.  The Shepard value where the moments are singular (fewer than three
    particles, or all on a line); NaN where no fluid particle is within the support."""
    out = np.full((points.shape[0], 3), np.nan)
    p_ref = pressure(eos_code, rho0, rho0, cs, p0)
    sigma = SIGMA[kernel_code, 1] / (h * h)
    support2 = support * support
    for k in range(points.shape[0]):
        px = points[k, 0]
        py = points[k, 1]
        # the moments of the basis (1, dx, dy) in units of the support, and their products with the values
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        b = np.zeros((3, 3))
        for i in range(n):
            if kind[i] != FLUID:
                continue
            dx = pos[i, 0] - px
            dy = pos[i, 1] - py
            r2 = dx * dx + dy * dy
            if r2 >= support2:
                continue
            w = sigma * shape(kernel_code, math.sqrt(r2) / h)[0] * mass[i] / rho[i]
            sx = dx / support
            sy = dy / support
            m00 += w
            m01 += w * sx
            m02 += w * sy
            m11 += w * sx * sx
            m12 += w * sx * sy
            m22 += w * sy * sy
            fp = pressure(eos_code, rho[i], rho0, cs, p0) - p_ref
            for c, f in enumerate((fp, vel[i, 0], vel[i, 1])):
                b[0, c] += w * f
                b[1, c] += w * sx * f
                b[2, c] += w * sy * f
        if m00 <= 0.0:
            continue
        # the first row of the inverse moment matrix (its cofactors over the determinant)
        c0 = m11 * m22 - m12 * m12
        c1 = m02 * m12 - m01 * m22
        c2 = m01 * m12 - m02 * m11
        det = m00 * c0 + m01 * c1 + m02 * c2
        for c in range(3):
            if det > 1e-8 * m00 * m00 * m00:
                out[k, c] = (c0 * b[0, c] + c1 * b[1, c] + c2 * b[2, c]) / det
            else:
                out[k, c] = b[0, c] / m00
    return out


@nb.njit(cache=True)
def ring_traction(center_x, center_y, radius, count, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code,
                  rho0, cs, p0, mu):
    """The force on what a circle encloses from the fluid outside it, the control-volume momentum balance of a
    steady flow (as a finite-volume code reports the force on a body; e.g. Schaefer & Turek 1996's line integral):

        F = sum_k [-p_k n_k + mu (grad u_k + grad u_k^T) n_k - rho0 u_k (u_k . n_k)] dl,  dl = 2 pi r / count,

    at ``count`` points on the circle of ``radius`` about the centre, n_k the outward normal.  p_k and u_k are the
    Shepard-normalised kernel sums of the FLUID particles (``shepard_probe``); grad u_k the renormalised
    gradient M^-1 sum_b V_b (u_b - u_k) grad W(x_k - x_b), M = sum_b V_b (x_b - x_k) (x) grad W (Randles &
    Libersky 1996), exact for a linear field.  The unsteady term -d/dt of the momentum inside the circle is
    left out: zero for a steady wake, and small beside the drag for a circle close to the body.  The pressure is
    the gauge one, P - P(rho0): a uniform pressure has no net force on a closed circle.

    Returns (Fx_pressure, Fy_pressure, Fx_rest, Fy_rest): the pressure part and the viscous and momentum-flux
    parts.  NaN where a point has no fluid within its support."""
    sigma = SIGMA[kernel_code, 1] / (h * h)
    norm_f = sigma / (h * h)
    support2 = support * support
    dl = 2.0 * math.pi * radius / count
    fpx = 0.0
    fpy = 0.0
    frx = 0.0
    fry = 0.0
    for k in range(count):
        theta = 2.0 * math.pi * (k + 0.5) / count
        nx = math.cos(theta)
        ny = math.sin(theta)
        px = center_x + radius * nx
        py = center_y + radius * ny
        den, sp, su, sv = _shepard_sums(px, py, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code,
                                        rho0, cs, p0)
        if den <= 0.0:
            return np.nan, np.nan, np.nan, np.nan
        pk = sp / den
        uk = su / den
        vk = sv / den
        m00 = 0.0
        m01 = 0.0
        m11 = 0.0
        gux = 0.0
        guy = 0.0
        gvx = 0.0
        gvy = 0.0
        for i in range(n):
            if kind[i] != FLUID:
                continue
            dx = px - pos[i, 0]
            dy = py - pos[i, 1]
            r2 = dx * dx + dy * dy
            if r2 >= support2 or r2 == 0.0:
                continue
            q = math.sqrt(r2) / h
            cw = mass[i] / rho[i] * norm_f * shape(kernel_code, q)[1] / q
            m00 -= cw * dx * dx
            m01 -= cw * dx * dy
            m11 -= cw * dy * dy
            du = vel[i, 0] - uk
            dv = vel[i, 1] - vk
            gux += cw * du * dx
            guy += cw * du * dy
            gvx += cw * dv * dx
            gvy += cw * dv * dy
        det = m00 * m11 - m01 * m01
        if det > 1e-2:
            dudx = (m11 * gux - m01 * guy) / det
            dudy = (m00 * guy - m01 * gux) / det
            dvdx = (m11 * gvx - m01 * gvy) / det
            dvdy = (m00 * gvy - m01 * gvx) / det
        else:
            dudx, dudy, dvdx, dvdy = gux, guy, gvx, gvy
        fpx -= pk * nx * dl
        fpy -= pk * ny * dl
        un = uk * nx + vk * ny
        frx += (mu * (2.0 * dudx * nx + (dudy + dvdx) * ny) - rho0 * uk * un) * dl
        fry += (mu * ((dudy + dvdx) * nx + 2.0 * dvdy * ny) - rho0 * vk * un) * dl
    return fpx, fpy, frx, fry


def ring_force(center, radius: float, dx: float, pos, vel, rho, mass, kind, n: int, kernel_code: int, h: float,
               support: float, eos_code: int, rho0: float, cs: float, p0: float, mu: float):
    """``ring_traction`` on a circle of ``radius`` with a point every ``dx`` of arc, over the particles within a
    support of it (picked out first, so each point's sums run over the annulus, not the whole domain)."""
    rows = np.flatnonzero(kind[:n] == FLUID)
    d = np.hypot(pos[rows, 0] - center[0], pos[rows, 1] - center[1])
    rows = rows[np.abs(d - radius) < support]
    count = max(int(round(2.0 * math.pi * radius / dx)), 8)
    return ring_traction(float(center[0]), float(center[1]), float(radius), count,
                         np.ascontiguousarray(pos[rows]), np.ascontiguousarray(vel[rows]), rho[rows], mass[rows],
                         kind[rows], rows.shape[0], kernel_code, h, support, eos_code, rho0, cs, p0, mu)
