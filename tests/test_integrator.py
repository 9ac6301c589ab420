"""Modified Verlet (Monaghan 1994) and kick-drift-kick are second order in time.

Smooth problem: a 16 x 16 periodic box with a smooth vortical + shear velocity field and a smooth
density perturbation (so that pressure, viscosity and continuity all act), integrated to T = 0.4
with fixed steps dt, dt/2, dt/4 (SolverSettings(dt_fixed=...)).  The error of each run is
estimated by Richardson differences: for an order-p method |y(dt) - y(dt/2)| / |y(dt/2) - y(dt/4)|
= 2^p, so second order gives 4; we require 3 to 5 for positions, velocities and densities.

The Euler re-coupling step taken every ``euler_period`` steps is first order per application
(local error O(dt^2)).  It is applied a fixed number of times only if its period is held fixed
in TIME, so ``euler_period`` is doubled when dt is halved (10, 20, 40 steps = every 0.04 time
units); the global error is then O(dt^2).  A control run with an Euler step every step (a
first-order scheme) must give a ratio near 2, which shows the test can tell the orders apart.
Kick-drift-kick has no such re-coupling and takes the same three step sizes.  No density filter:
one applied every N steps is not a time integration and would hide the order.
"""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.registry import FLUID
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings

N_SIDE = 16
T_END = 0.4
DT = 0.004  # CFL limit 0.25 h / cs = 0.0086
EULER_PERIOD = 10


def run(dt: float, euler_period: int, viscosity: str = "morris", integrator: str = "paper"):
    dx = 1.0 / N_SIDE
    gx, gy = np.meshgrid((np.arange(N_SIDE) + 0.5) * dx, (np.arange(N_SIDE) + 0.5) * dx)
    pos = np.c_[gx.ravel(), gy.ravel()]
    x, y = pos.T
    n = len(pos)
    tau = 2 * np.pi
    vel = np.c_[0.1 * np.sin(tau * x) * np.cos(tau * y) + 0.05 * np.sin(tau * y),
                -0.1 * np.cos(tau * x) * np.sin(tau * y) + 0.03 * np.cos(tau * x)]
    rho = 1.0 + 0.01 * np.cos(tau * x) * np.cos(2 * tau * y)
    s = SolverSettings(kernel="quintic", viscosity=viscosity, eos="background", h=1.1 * dx, cs=2.0, nu=0.005,
                       rho0=1.0, p0=0.2, dt_fixed=dt, euler_period=euler_period, density_filter="none",
                       integrator=integrator)
    solver = Solver(s, Box((0.0, 0.0), (1.0, 1.0), (True, True)),
                    Particles(pos=pos, vel=vel, rho=rho, mass=np.full(n, dx * dx), kind=np.full(n, FLUID)))
    for _ in range(int(round(T_END / dt))):
        solver.step()
    assert solver.time == pytest.approx(T_END)
    p = solver.p
    return p.pos[: p.n].copy(), p.vel[: p.n].copy(), p.rho[: p.n].copy()


def ratios(periods, integrator="paper"):
    runs = [run(DT / 2**i, periods[i], integrator=integrator) for i in range(3)]
    out = {}
    for j, name in enumerate(("pos", "vel", "rho")):
        d1 = np.abs(runs[0][j] - runs[1][j]).max()
        d2 = np.abs(runs[1][j] - runs[2][j]).max()
        out[name] = d1 / d2
    return out


def test_modified_verlet_is_second_order():
    got = ratios([EULER_PERIOD * 2**i for i in range(3)])  # Euler step every 0.04 time units in all runs
    for name, ratio in got.items():
        assert 3.0 <= ratio <= 5.0, f"{name}: error ratio {ratio:.3f} on halving dt (expected ~4): {got}"


def test_order_test_detects_a_first_order_scheme():
    got = ratios([1, 1, 1])  # Euler every step: first order
    for name, ratio in got.items():
        assert 1.5 <= ratio <= 2.8, f"{name}: first-order control gave ratio {ratio:.3f}: {got}"


def test_kick_drift_kick_is_second_order():
    got = ratios([1, 1, 1], integrator="kdk")
    for name, ratio in got.items():
        assert 3.0 <= ratio <= 5.0, f"{name}: error ratio {ratio:.3f} on halving dt (expected ~4): {got}"


def test_kick_drift_kick_with_one_search_is_first_order():
    """integrator=kdk_one_search takes the density rate at x^n+1 instead of the midpoint: first order in time
    (in the velocity and the density it is kick-drift-kick's Stormer-Verlet, so it stays as stable; the error
    comes from the positions the rate is evaluated at).  Measured 2.0, 2.25, 1.95."""
    got = ratios([1, 1, 1], integrator="kdk_one_search")
    for name, ratio in got.items():
        assert 1.5 <= ratio <= 2.8, f"{name}: error ratio {ratio:.3f} on halving dt (expected ~2): {got}"
