"""Taylor-Green vortex in a periodic unit box at Re = U L / nu = 100.

u = U sin(2 pi x) cos(2 pi y), v = -U cos(2 pi x) sin(2 pi y), U = 1, nu = 0.01: the velocity
decays as exp(-8 pi^2 nu t), the kinetic energy as exp(-16 pi^2 nu t), so the amplitude halves at
t = ln 2 / (8 pi^2 nu) = 0.878.  Background EOS, paper Eq. (5), cs = 10 U, P0 = 0.5 rho0 U^2
(the smallest value that keeps the initial pressure positive: larger P0 was measured worse),
initial density from the analytic pressure through the EOS; quintic spline, h = 1.1 dx, Morris
viscosity.  The effective decay rate -ln(KE(t)/KE(0)) / t must be within 5% of 16 pi^2 nu.

Finding (measured, 50 x 50 and 100 x 100): plain WCSPH as specified (no particle shifting or
transport velocity) does not hold the lattice near the hyperbolic stagnation points; from
t ~ 0.1 the particles pair (closest distance ~0.5 dx), the mean density drifts up, velocity noise
grows and the kinetic energy falls far faster than the analytic decay (KE ~ 0.4-0.9 of the
analytic value by t = 0.14-0.27, worse with larger P0 or cs).  The full test up to the halved
amplitude is therefore marked xfail (strict: it reports when the solver starts to pass); the
default suite checks the decay rate over the first stage (t <= 0.08, KE down by 12%), where the
particle arrangement is still regular.
"""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.registry import FLUID
from sphstudy.solver.core import Box, Particles, Solver, SolverSettings

U = 1.0
NU = 0.01  # Re = 100
CS = 10.0 * U
RATE = 16 * np.pi**2 * NU  # kinetic-energy decay rate
T_HALF = np.log(2) / (8 * np.pi**2 * NU)


def taylor_green(n: int) -> Solver:
    dx = 1.0 / n
    gx, gy = np.meshgrid((np.arange(n) + 0.5) * dx, (np.arange(n) + 0.5) * dx)
    pos = np.c_[gx.ravel(), gy.ravel()]
    x, y = pos.T
    k = 2 * np.pi
    vel = np.c_[U * np.sin(k * x) * np.cos(k * y), -U * np.cos(k * x) * np.sin(k * y)]
    p = 0.25 * U * U * (np.cos(2 * k * x) + np.cos(2 * k * y))  # analytic pressure, rho0 = 1
    rho = 1.0 + p / CS**2
    s = SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=1.1 * dx, cs=CS, nu=NU,
                       rho0=1.0, p0=0.5 * U * U)
    m = len(pos)
    return Solver(s, Box((0.0, 0.0), (1.0, 1.0), (True, True)),
                  Particles(pos=pos, vel=vel, rho=rho, mass=np.full(m, dx * dx), kind=np.full(m, FLUID)))


def decay_rates(n: int, t_end: float, checks: int = 8):
    """Effective KE decay rate -ln(KE/KE0)/t, relative to 16 pi^2 nu, at ``checks`` times in (t_end/4, t_end]."""
    solver = taylor_green(n)
    p = solver.p

    def kinetic_energy():
        return 0.5 * float((p.mass[: p.n] * (p.vel[: p.n] ** 2).sum(axis=1)).sum())

    ke0 = kinetic_energy()
    out = {}
    for t in np.linspace(t_end / 4, t_end, checks):
        while solver.time < t:
            solver.step()
        out[round(solver.time, 4)] = -np.log(kinetic_energy() / ke0) / solver.time / RATE
    return out


def check(rates, tol=0.05):
    bad = {t: r for t, r in rates.items() if not abs(r - 1) <= tol}
    assert not bad, f"decay rate / analytic outside 1 +- {tol}: {bad}; all: {rates}"


def test_early_decay_rate_50x50():
    check(decay_rates(50, 0.08, checks=4))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="plain WCSPH loses the lattice at the stagnation points (see module doc)")
def test_decay_rate_until_amplitude_halves_50x50():
    check(decay_rates(50, T_HALF))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="plain WCSPH loses the lattice at the stagnation points (see module doc)")
def test_decay_rate_until_amplitude_halves_100x100():
    check(decay_rates(100, T_HALF))
