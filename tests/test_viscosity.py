"""Each viscosity formula, paper Eqs. (6)-(9), approximates (mu / rho) lap v on a lattice.

This is the check that exposed the sign misprint of Eqs. (8) and (9) (docs/numerics.md): as printed they
are anti-diffusive (about -1 times nu lap u for a shear field); with v_ba = v_b - v_a they match.
Quintic spline, h = 1.1 dx, 40 x 40 periodic lattice, k = 2 pi; the discrete sums are within
about 1.6% of the continuum value (0.4% for Eqs. (6), (7)), so 3% is a clear pass/fail line.
"""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.registry import FLUID, VISCOSITIES
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings

NU = 0.01
K = 2 * np.pi
TOL = 0.03


def viscous_acceleration(viscosity, field, kernel="quintic", h_over_dx=1.1, n=40):
    """acc_v on an n x n periodic unit lattice for u = sin(k y) e_x ('shear') or sin(k x) e_x ('compressive')."""
    dx = 1.0 / n
    gx, gy = np.meshgrid((np.arange(n) + 0.5) * dx, (np.arange(n) + 0.5) * dx)
    pos = np.c_[gx.ravel(), gy.ravel()]
    N = len(pos)
    arg = K * (pos[:, 1] if field == "shear" else pos[:, 0])
    vel = np.zeros((N, 2))
    vel[:, 0] = np.sin(arg)
    s = SolverSettings(kernel=kernel, viscosity=viscosity, eos="linear", h=h_over_dx * dx, cs=1.0, nu=NU)
    p = Particles(pos=pos, vel=vel, rho=np.ones(N), mass=np.full(N, dx * dx), kind=np.full(N, FLUID))
    solver = Solver(s, Box((0.0, 0.0), (1.0, 1.0), (True, True)), p)
    solver.compute_rhs()
    return solver.acc_v[:N].copy(), np.sin(arg)


def check(acc, shape, expected_amplitude, tol=TOL):
    """acc_x = A shape(x) with A within tol of expected; acc_y = 0; pointwise error within tol."""
    fitted = (acc[:, 0] @ shape) / (shape @ shape)
    assert np.sign(fitted) == np.sign(expected_amplitude), f"wrong sign: {fitted:.4g} vs {expected_amplitude:.4g}"
    assert abs(fitted / expected_amplitude - 1) < tol, f"amplitude {fitted:.5g} vs {expected_amplitude:.5g}"
    err = np.abs(acc[:, 0] - expected_amplitude * shape).max()
    assert err < tol * abs(expected_amplitude), f"pointwise error {err / abs(expected_amplitude):.3%}"
    assert np.abs(acc[:, 1]).max() < 1e-10 * abs(expected_amplitude)


@pytest.mark.parametrize("viscosity", VISCOSITIES.names)
def test_shear_field_gives_nu_laplacian(viscosity):
    """u = sin(k y) e_x is divergence free: every formula must give nu lap u = -nu k^2 sin(k y)."""
    acc, shape = viscous_acceleration(viscosity, "shear")
    check(acc, shape, -NU * K * K)


@pytest.mark.parametrize("viscosity,factor", [("morris", 1.0), ("shao_lo", 1.0), ("incompressible", 1.0),
                                               ("takeda", 4.0 / 3.0)])
def test_compressive_field(viscosity, factor):
    """u = sin(k x) e_x: lap u = grad div u = -k^2 sin(k x) e_x.  Eqs. (6), (7), (9) give nu lap u;
    Takeda's Eq. (8) gives nu [lap u + 1/3 grad div u] = -(4/3) nu k^2 sin(k x)."""
    acc, shape = viscous_acceleration(viscosity, "compressive")
    check(acc, shape, -factor * NU * K * K)


@pytest.mark.parametrize("kernel,h_over_dx", [("cubic", 1.3), ("wendland", 1.3), ("quadratic", 1.3)])
def test_first_derivative_forms_with_other_kernels(kernel, h_over_dx):
    """Eqs. (6) and (7) need only dW/dr: they work with every kernel (measured within 2.9% at
    h = 1.3 dx, the Wendland C2 worst; tolerance 4%).  Eqs. (8), (9) with these kernels at h = 1.3 dx
    are 6-12% off on this lattice and are not asserted here."""
    for viscosity in ("morris", "shao_lo"):
        acc, shape = viscous_acceleration(viscosity, "shear", kernel=kernel, h_over_dx=h_over_dx)
        check(acc, shape, -NU * K * K, tol=0.04)
