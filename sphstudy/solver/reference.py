"""A plain NumPy reference of one SPH right-hand-side evaluation, for testing the compiled step.

Written for clarity, not speed: every pair (a, b) of live particles is visited (O(N^2)), the
distance uses the minimum image along periodic axes, and every term is taken directly from the
printed formulas of Gholami Korzani et al. (2017), Sections 2.1-2.3, with the corrections
recorded in docs/numerics.md ("Misprints of the paper"):

* the 2D quintic spline normalisation is 7/(478 pi h^2), not the printed 7/(47 pi h^2);
* the 3D Wendland C2 normalisation is 21/(16 pi h^3), not the printed 7/(8 pi h^3);
* Eqs. (8) and (9) are used with v_ba = v_b - v_a in place of the printed v_ab.

The kernels here are an independent implementation (the printed piecewise forms, with explicit
branches), not the truncated-power forms of ``sphstudy.solver.kernels``.

Interaction rules (as ``sphstudy.solver.numba.step.pair_sums``, paper Sections 2.4.1-2.4.2):

* FLUID particles feel every live particle (fluid, boundary, inflow, outflow);
* BOUNDARY particles feel only FLUID particles (they carry Eqs. (1) and (2) so that the force on
  a body is the sum of m a over its particles), and are not moved by the result;
* INFLOW and OUTFLOW particles act on the fluid but are not acted upon: their rows are zero;
* DEAD particles take no part.

No-slip (Morris et al. 1997; Takeda et al. 1994; paper Section 2.4.1): in the viscous term only,
the relative velocity of a fluid particle a and a boundary particle b is beta (v_a - v_b) with
beta = min(beta_max, 1 + d_b / d_a), where d_b is the depth of b below the wall surface
(``depth[b]``) and d_a the height of a above the tangent plane through b's surface point,
d_a = (x_a - x_b) . n_b - d_b, with n_b the outward unit normal of b (``normal[b]``); beta =
beta_max when d_a <= 0.  The same factor, computed from the boundary particle's normal and
depth, is used when the boundary particle is the one receiving the sum.

Units: any consistent set.
"""
from __future__ import annotations

import math

import numpy as np

from ..registry import BOUNDARY, DEAD, FLUID, INFLOW, OUTFLOW

# --------------------------------------------------------------------------------------------
# Kernels, paper Eqs. (10)-(13): W(r, h), dW/dr and d2W/dr2, each from its printed piecewise form
# --------------------------------------------------------------------------------------------


def alpha_d(name: str, h: float, dim: int) -> float:
    """Normalisation alpha_d of the paper's kernels, Eqs. (10)-(13), in 2 or 3 dimensions.

    Printed values, except the two misprints found by integrating each kernel (docs/numerics.md):
    2D quintic spline 7/(478 pi h^2) (printed 7/(47 pi h^2)) and 3D Wendland C2
    21/(16 pi h^3) (printed 7/(8 pi h^3)).
    """
    table = {
        "quadratic": (2.0 / math.pi, 5.0 / (4.0 * math.pi)),  # Eq. (10)
        "cubic": (10.0 / (7.0 * math.pi), 1.0 / math.pi),  # Eq. (11)
        "wendland": (7.0 / (4.0 * math.pi), 21.0 / (16.0 * math.pi)),  # Eq. (12), 3D corrected
        "quintic": (7.0 / (478.0 * math.pi), 1.0 / (120.0 * math.pi)),  # Eq. (13), 2D corrected
    }
    if dim not in (2, 3):
        raise ValueError(f"dim={dim}: the paper gives 2D and 3D normalisations only")
    return table[name][dim - 2] / h**dim


def kernel_support(name: str) -> float:
    """Support radius in units of h: 3 for the quintic spline (Eq. (13)), 2 for the others."""
    return 3.0 if name == "quintic" else 2.0


def _quadratic(q: float) -> tuple[float, float, float]:
    """Quadratic kernel of Johnson et al. (1996), paper Eq. (10): shape f(q), f'(q), f''(q)."""
    if q < 2.0:  # zero from the edge of the support on (f''(2) = 3/8 would otherwise leak out)
        return 3.0 / 16.0 * q * q - 0.75 * q + 0.75, 3.0 / 8.0 * q - 0.75, 3.0 / 8.0
    return 0.0, 0.0, 0.0


def _cubic(q: float) -> tuple[float, float, float]:
    """Cubic B-spline of Monaghan (1988), paper Eq. (11): shape f(q), f'(q), f''(q)."""
    if q <= 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q**3, -3.0 * q + 2.25 * q * q, -3.0 + 4.5 * q
    if q <= 2.0:
        return 0.25 * (2.0 - q) ** 3, -0.75 * (2.0 - q) ** 2, 1.5 * (2.0 - q)
    return 0.0, 0.0, 0.0


def _wendland(q: float) -> tuple[float, float, float]:
    """Wendland C2 (Wendland 1995), paper Eq. (12): f = (1 - q/2)^4 (2q + 1), f', f''."""
    if q <= 2.0:
        t = 1.0 - 0.5 * q
        # f' = -2 t^3 (2q + 1) + 2 t^4 = -5 q t^3;  f'' = -5 t^3 + 7.5 q t^2
        return t**4 * (2.0 * q + 1.0), -5.0 * q * t**3, -5.0 * t**3 + 7.5 * q * t * t
    return 0.0, 0.0, 0.0


def _quintic(q: float) -> tuple[float, float, float]:
    """Quintic spline (Schoenberg 1946; Morris et al. 1997), paper Eq. (13): f(q), f'(q), f''(q)."""
    if q <= 1.0:
        f = (3 - q) ** 5 - 6 * (2 - q) ** 5 + 15 * (1 - q) ** 5
        d1 = -5 * (3 - q) ** 4 + 30 * (2 - q) ** 4 - 75 * (1 - q) ** 4
        d2 = 20 * (3 - q) ** 3 - 120 * (2 - q) ** 3 + 300 * (1 - q) ** 3
    elif q <= 2.0:
        f = (3 - q) ** 5 - 6 * (2 - q) ** 5
        d1 = -5 * (3 - q) ** 4 + 30 * (2 - q) ** 4
        d2 = 20 * (3 - q) ** 3 - 120 * (2 - q) ** 3
    elif q <= 3.0:
        f = (3 - q) ** 5
        d1 = -5 * (3 - q) ** 4
        d2 = 20 * (3 - q) ** 3
    else:
        f = d1 = d2 = 0.0
    return float(f), float(d1), float(d2)


_SHAPES = {"quadratic": _quadratic, "cubic": _cubic, "wendland": _wendland, "quintic": _quintic}


def kernel(name: str, r: float, h: float, dim: int = 2) -> tuple[float, float, float]:
    """W(r, h), dW/dr and d2W/dr2 of kernel ``name`` (paper Eqs. (10)-(13)), units 1/length^dim.

    W = alpha_d f(q) with q = r / h, so dW/dr = alpha_d f'(q) / h and d2W/dr2 = alpha_d f''(q) / h^2.
    """
    a = alpha_d(name, h, dim)
    f, d1, d2 = _SHAPES[name](r / h)
    return a * f, a * d1 / h, a * d2 / (h * h)


# --------------------------------------------------------------------------------------------
# Equations of state, paper Eqs. (3)-(5)
# --------------------------------------------------------------------------------------------


def eos_pressure(name: str, rho: np.ndarray, rho0: float, cs: float, p0: float) -> np.ndarray:
    """Pressure from density.

    ideal_gas: P = Cs^2 rho, paper Eq. (3) (Morris et al. 1997);
    linear: P = Cs^2 (rho - rho0), paper Eq. (4);
    background: P = P0 + Cs^2 (rho - rho0), paper Eq. (5), P0 = beta Cs^2 rho0 (docs/numerics.md).
    """
    rho = np.asarray(rho, dtype=float)
    if name == "ideal_gas":
        return cs**2 * rho
    if name == "linear":
        return cs**2 * (rho - rho0)
    if name == "background":
        return p0 + cs**2 * (rho - rho0)
    raise ValueError(f"unknown eos {name!r}")


# --------------------------------------------------------------------------------------------
# Viscous terms, paper Eqs. (6)-(9), for one pair
# --------------------------------------------------------------------------------------------


def viscous_term(name: str, dim: int, m_b: float, rho_a: float, rho_b: float, mu_a: float, mu_b: float,
                 v_ab: np.ndarray, x_ab: np.ndarray, r: float, dw: float, d2w: float) -> np.ndarray:
    """Contribution of particle b to {(mu / rho) lap v}_a (acceleration units).

    ``v_ab`` = v_a - v_b (already multiplied by the no-slip factor beta for a fluid-boundary
    pair), ``x_ab`` = x_a - x_b, r = |x_ab|, dw = dW/dr and d2w = d2W/dr2 at r.

    morris: paper Eq. (6) (Morris et al. 1997):
        m_b (mu_a + mu_b) v_ab / (rho_a rho_b) (1/r dW/dr).
    shao_lo: paper Eq. (7) (Shao and Lo 2003):
        4 m_b (mu_a + mu_b) v_ab / (rho_a + rho_b)^2 (1/r dW/dr).
    takeda: paper Eq. (8) (Takeda et al. 1994), with v_ba = v_b - v_a in place of v_ab:
        m_b (mu_a + mu_b) / (2 rho_a rho_b) [v_ba (n + 1/3) (1/r dW/dr)
            + ((v_ba . x_ab) / 3 x_ab + r^2 v_ba) (1/r) d/dr (1/r dW/dr)].
    incompressible: paper Eq. (9), with v_ba = v_b - v_a in place of v_ab:
        m_b (mu_a + mu_b) / (2 rho_a rho_b) [n v_ba (1/r dW/dr) + r v_ba d/dr (1/r dW/dr)].
    Here d/dr (1/r dW/dr) = d2W/dr2 / r - dW/dr / r^2.
    """
    f = dw / r  # (1/r) dW/dr
    if name == "morris":
        return m_b * (mu_a + mu_b) * v_ab / (rho_a * rho_b) * f
    if name == "shao_lo":
        return 4.0 * m_b * (mu_a + mu_b) * v_ab / (rho_a + rho_b) ** 2 * f
    df = d2w / r - dw / (r * r)  # d/dr (1/r dW/dr)
    v_ba = -v_ab
    pre = m_b * (mu_a + mu_b) / (2.0 * rho_a * rho_b)
    if name == "takeda":
        return pre * (v_ba * (dim + 1.0 / 3.0) * f + (np.dot(v_ba, x_ab) / 3.0 * x_ab + r * r * v_ba) * df / r)
    if name == "incompressible":
        return pre * (dim * v_ba * f + r * v_ba * df)
    raise ValueError(f"unknown viscosity {name!r}")


def no_slip_beta(x_fluid_minus_wall: np.ndarray, normal_b: np.ndarray, depth_b: float, beta_max: float) -> float:
    """Mirror factor beta = min(beta_max, 1 + d_b / d_a) (Morris et al. 1997, Takeda et al. 1994).

    ``x_fluid_minus_wall`` = x_fluid - x_boundary; d_a = that vector . n_b - d_b is the fluid
    particle's height above the wall's tangent plane, d_b = ``depth_b``.  beta_max when d_a <= 0.
    """
    d_a = float(np.dot(x_fluid_minus_wall, normal_b)) - depth_b
    if d_a > 0.0:
        return min(beta_max, 1.0 + depth_b / d_a)
    return beta_max


# --------------------------------------------------------------------------------------------
# One right-hand side: paper Eqs. (1) and (2)
# --------------------------------------------------------------------------------------------


def minimum_image(dx: np.ndarray, length: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Separation vector folded to its nearest periodic image along periodic axes (paper Section 2.4.3)."""
    out = np.array(dx, dtype=float)
    for d in range(out.shape[-1]):
        if periodic[d]:
            out[..., d] -= length[d] * np.round(out[..., d] / length[d])
    return out


def reference_rhs(pos, vel, rho, mass, kind, normal, depth, settings, box, h=None):
    """Pressure acceleration, viscous acceleration and d rho / dt of every particle (2D).

    Continuity, paper Eq. (1):  d rho_a / dt = rho_a sum_b (m_b / rho_b) (v_a - v_b) . grad_a W_ab.
    Momentum, paper Eq. (2):    d v_a / dt = - sum_b m_b (P_a / rho_a^2 + P_b / rho_b^2) grad_a W_ab
                                             + {(mu / rho) lap v}_a,
    with grad_a W_ab = (x_ab / r_ab) dW/dr, pressure from Eqs. (3)-(5) and the viscous term from
    Eqs. (6)-(9) (``viscous_term``); mu_a = mu_b = rho0 nu.  Body forces are not included.

    Arguments are the first-n rows of the particle arrays; ``settings`` is a SolverSettings and
    ``box`` a Box.  Returns (acc_p, acc_v, drho) with shapes (n, 2), (n, 2), (n,).  ``h``: a smoothing length per
    particle; a pair then takes the kernel at h_ab = (h_a + h_b) / 2 (Vacondio et al. 2013).
    """
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    rho = np.asarray(rho, dtype=float)
    mass = np.asarray(mass, dtype=float)
    kind = np.asarray(kind)
    normal = np.asarray(normal, dtype=float)
    depth = np.asarray(depth, dtype=float)
    n = pos.shape[0]
    dim = 2
    s = settings
    length = np.asarray(box.length, dtype=float)
    periodic = np.asarray(box.periodic, dtype=bool)
    hs = np.full(pos.shape[0], s.h) if h is None else np.asarray(h, dtype=float)
    mu = s.mu
    pressure = eos_pressure(s.eos, rho, s.rho0, s.cs, s.p0)

    acc_p = np.zeros((n, 2))
    acc_v = np.zeros((n, 2))
    drho = np.zeros(n)
    for a in range(n):
        if kind[a] in (INFLOW, OUTFLOW, DEAD):
            continue  # not acted upon (paper Section 2.4.2) / not present
        # all pairs: separations to every particle, then the pair terms for those in the support
        x_all = minimum_image(pos[a] - pos, length, periodic)
        r_all = np.hypot(x_all[:, 0], x_all[:, 1])
        h_ab = 0.5 * (hs[a] + hs)
        for b in np.flatnonzero((r_all < kernel_support(s.kernel) * h_ab) & (r_all > 0.0)):
            if b == a or kind[b] == DEAD:
                continue
            if kind[a] == BOUNDARY and kind[b] != FLUID:
                continue  # boundary particles see only the fluid
            x_ab = x_all[b]
            r = float(r_all[b])
            _, dw, d2w = kernel(s.kernel, r, float(h_ab[b]), dim)
            grad_w = x_ab / r * dw  # grad_a W_ab
            v_ab = vel[a] - vel[b]
            drho[a] += rho[a] * mass[b] / rho[b] * np.dot(v_ab, grad_w)  # Eq. (1)
            acc_p[a] -= mass[b] * (pressure[a] / rho[a] ** 2 + pressure[b] / rho[b] ** 2) * grad_w  # Eq. (2)
            if kind[a] == FLUID and kind[b] == BOUNDARY:
                v_ab = no_slip_beta(x_ab, normal[b], depth[b], s.beta_max) * v_ab
            elif kind[a] == BOUNDARY:  # and b is fluid
                v_ab = no_slip_beta(-x_ab, normal[a], depth[a], s.beta_max) * v_ab
            acc_v[a] += viscous_term(s.viscosity, dim, mass[b], rho[a], rho[b], mu, mu, v_ab, x_ab, r, dw, d2w)
    return acc_p, acc_v, drho
