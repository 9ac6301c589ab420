"""Mass and linear momentum in a periodic box (paper Eqs. (1), (2) with modified Verlet).

The pressure term of Eq. (2) and every viscosity formula, Eqs. (6)-(9), are antisymmetric in the
pair (a, b) once multiplied by the masses, and modified Verlet updates v by sums of m a; so total
momentum sum m v must be conserved to round-off.  Mass is carried by the particles and must not
change at all.  20 x 20 particles, jittered, with a mean flow and a vortical + compressive
perturbation, 1000 steps for each viscosity formula.
"""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.registry import FLUID, VISCOSITIES
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings

N_SIDE = 20
STEPS = 1000


def make_solver(viscosity: str, seed: int = 3) -> Solver:
    rng = np.random.default_rng(seed)
    dx = 1.0 / N_SIDE
    gx, gy = np.meshgrid((np.arange(N_SIDE) + 0.5) * dx, (np.arange(N_SIDE) + 0.5) * dx)
    pos = np.c_[gx.ravel(), gy.ravel()] + rng.uniform(-0.1, 0.1, (N_SIDE * N_SIDE, 2)) * dx
    pos %= 1.0
    x, y = pos.T
    vel = np.c_[0.3 + 0.2 * np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y) + 0.05 * np.sin(2 * np.pi * x),
                -0.2 - 0.2 * np.cos(2 * np.pi * x) * np.sin(2 * np.pi * y)]
    n = len(pos)
    mass = dx * dx * (1.0 + 0.1 * rng.uniform(-1, 1, n))  # unequal masses: conservation must not rely on symmetry
    rho = 1.0 + 0.01 * rng.standard_normal(n)
    s = SolverSettings(kernel="quintic", viscosity=viscosity, eos="background", h=1.1 * dx, cs=5.0, nu=0.01,
                       rho0=1.0, p0=0.07 * 25.0, euler_period=40)
    return Solver(s, Box((0.0, 0.0), (1.0, 1.0), (True, True)), Particles(pos=pos, vel=vel, rho=rho, mass=mass,
                                                                         kind=np.full(n, FLUID)))


@pytest.mark.parametrize("viscosity", VISCOSITIES.names)
def test_mass_and_momentum_conserved(viscosity):
    solver = make_solver(viscosity)
    p = solver.p
    mass0 = p.mass[: p.n].sum()
    mom0 = (p.mass[: p.n, None] * p.vel[: p.n]).sum(axis=0)
    scale = (p.mass[: p.n, None] * np.abs(p.vel[: p.n])).sum(axis=0)
    ke0 = 0.5 * (p.mass[: p.n] * (p.vel[: p.n] ** 2).sum(1)).sum()
    for _ in range(STEPS):
        solver.step()
    assert np.all(np.isfinite(p.vel[: p.n])) and np.all(np.isfinite(p.rho[: p.n]))
    assert p.mass[: p.n].sum() == mass0
    assert p.count(FLUID) == N_SIDE * N_SIDE
    mom = (p.mass[: p.n, None] * p.vel[: p.n]).sum(axis=0)
    drift = np.abs(mom - mom0) / np.abs(mom0)
    assert np.all(drift <= 1e-10), f"momentum drift {drift} after {STEPS} steps"
    assert np.all(np.abs(mom - mom0) <= 1e-10 * scale)
    # the run did something: the perturbation decays / is redistributed, particles moved
    ke = 0.5 * (p.mass[: p.n] * (p.vel[: p.n] ** 2).sum(1)).sum()
    assert ke < ke0
    assert solver.time > 0.1
