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
