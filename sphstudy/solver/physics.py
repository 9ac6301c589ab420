"""Equations of state and viscous pair terms, as compiled scalar functions.

Units: any consistent set; the cylinder scene uses D = U = rho0 = 1.
"""
from __future__ import annotations

import numba as nb


@nb.njit(cache=True, error_model="numpy")
def pressure(eos_code, rho, rho0, cs, p0):
    """Pressure from density.

    ideal_gas (0): P = Cs^2 rho, paper Eq. (3) (Morris et al. 1997);
    linear (1): P = Cs^2 (rho - rho0), paper Eq. (4);
    background (2): P = P0 + Cs^2 (rho - rho0), paper Eq. (5), with P0 = beta Cs^2 rho0.
    """
    if eos_code == 0:
        return cs * cs * rho
    elif eos_code == 1:
        return cs * cs * (rho - rho0)
    return p0 + cs * cs * (rho - rho0)


@nb.njit(cache=True, error_model="numpy")
def viscous_pair(visc_code, dim, m_b, vol_b, rho_a, rho_b, mu, mu_over_rho_a, vx, vy, rx, ry, r2, f_grad, d2w):
    """Viscous acceleration of particle a due to b, for v_ab = (vx, vy), x_ab = (rx, ry).

    f_grad is F = (1/r) dW/dr and d2w is d2W/dr2 at r_ab; vol_b = m_b / rho_b.  The dynamic
    viscosity is uniform (mu_a = mu_b = mu), so m_b (mu_a + mu_b) / (rho_a rho_b) = 2 (mu / rho_a) vol_b.

    morris (0): paper Eq. (6), Morris et al. 1997.
    shao_lo (1): paper Eq. (7), Shao and Lo 2003.
    takeda (2): paper Eq. (8), Takeda et al. 1994, with v_ba = -v_ab in place of v_ab: as
        printed the term is anti-diffusive (docs/numerics.md; checked in tests/test_viscosity.py).
        Equals nu [lap v + 1/3 grad(div v)] for a smooth field.
    incompressible (3): paper Eq. (9) with v_ba in place of v_ab, which reduces to
        nu sum V_b v_ba lap W, lap W = d2W/dr2 + (n - 1) F.
    Equations (8) and (9) need d/dr (F) / r = (d2W/dr2 - F) / r^2.
    """
    if visc_code == 0:
        c = 2.0 * mu_over_rho_a * vol_b * f_grad
        return c * vx, c * vy
    elif visc_code == 1:
        s = rho_a + rho_b
        c = 8.0 * m_b * mu / (s * s) * f_grad
        return c * vx, c * vy
    g = (d2w - f_grad) / r2
    pre = mu_over_rho_a * vol_b
    if visc_code == 2:
        # v_ba = -v_ab
        vdotx = -(vx * rx + vy * ry)
        a = (dim + 1.0 / 3.0) * f_grad + r2 * g
        return pre * (-vx * a + vdotx / 3.0 * rx * g), pre * (-vy * a + vdotx / 3.0 * ry * g)
    a = dim * f_grad + r2 * g
    return -pre * vx * a, -pre * vy * a


@nb.njit(cache=True, error_model="numpy")
def wall_pair_velocity(wall_code, beta_max, fluid_first, w0, w1, w2, vx, vy, rx, ry, vfx, vfy):
    """v_ab of the viscous term for a pair of a FLUID and a wall (BOUNDARY) particle; x_ab = (rx, ry) and
    (vx, vy) = v_a - v_b with a the first of the pair, ``fluid_first`` where a is the fluid one, (vfx, vfy) the fluid
    particle's velocity, (w0, w1, w2) the wall particle's row of the wall array.

    wall_code 1 (Adami, Hu & Adams 2012, Eq. (23)): the wall particle's velocity in the viscous term is the
    extrapolated (w0, w1) = 2 u_wall - (Shepard average of the fluid's), against the fluid's own.
    wall_code 0 (Morris et al. 1997, Takeda et al. 1994; paper Section 2.4.1): beta (v_a - v_b), beta = min(beta_max,
    1 + d_w / d_f), d_w = w2 the wall particle's depth below the surface and d_f the fluid particle's distance above
    the tangent plane through the wall particle's surface point, (w0, w1) its normal.  Scalars only, so that both
    engines' walks call it (an array argument would cost reference counts in the CPU's loops)."""
    if wall_code == 1:
        if fluid_first:
            return vfx - w0, vfy - w1
        return w0 - vfx, w1 - vfy
    if fluid_first:
        d_fluid = rx * w0 + ry * w1 - w2
    else:
        d_fluid = -(rx * w0 + ry * w1) - w2
    beta = beta_max
    if d_fluid > 0.0:
        beta = min(beta_max, 1.0 + w2 / d_fluid)
    return vx * beta, vy * beta
