"""Start-up of Poiseuille and Couette flow between parallel plates, Morris et al. (1997), Section 4.

Plates a distance L = 1e-3 m apart, nu = 1e-6 m^2/s, rho0 = 1e3 kg/m^3, periodic along x.
Poiseuille: body force F = 2e-4 m/s^2 on the fluid, u_max = F L^2 / (8 nu) = 2.5e-5 m/s.
Couette: upper plate moving at V0 = 2.5e-5 m/s from t = 0.
The plates are BOUNDARY particles, four layers (covering the quintic spline's support 3.3 dx),
the wall surface half a spacing from the first layer, outward normal into the fluid, depth
below the surface; the no-slip condition is the mirrored artificial velocity of Morris et al.
(1997) (sphstudy.solver.numba.step.pair_sums).  Quintic spline, h = 1.1 dx, Morris viscosity, Eq. (6),
linear EOS, Eq. (4).  The SPH velocity of every fluid particle is compared with the series
solutions (Morris et al. 1997, Eqs. (21)-(22)) at t = 0.0225, 0.045, 0.1125, 0.225 s (within 2% of
the peak velocity) and at t = 1 s, steady state (within 1%).

The paper's wall runs with modified Verlet (an Euler step every 40 steps), no density filter and:
* ``beta_max = 10``: with the wall surface half a spacing from the first layer, every pair of a
  first-layer fluid particle (d_a = dx/2) with a wall particle has 1 + d_b/d_a >= 2, so the default
  cap beta_max = 1.5 always binds there and the wall slips: about 4.5% steady-state error at 20
  particles across.  Uncapped (1 + d_b/d_a <= 8 on this lattice) the error is about 0.4%.
* ``c_visc = 0.025`` in the viscous time-step criterion, paper Eq. (15), instead of 0.125: the
  leapfrog part of modified Verlet is unstable for diffusion (its parasitic root grows like
  1 + lambda dt per step), and between Euler re-couplings (every 40 steps) that growth must stay
  small; at dt = 0.125 h^2/nu the run blows up within 30 steps, at 0.0375 h^2/nu within ~2000.

The Adami et al. (2012) wall (sphstudy.solver.walls) with kick-drift-kick and delta-SPH runs with the
numerics of a modern cylinder run, c_visc = 0.125 and no cap: measured at 20 across, Poiseuille 0.38-0.52 %
and Couette 0.03-0.59 % of the peak velocity over the check times (the paper's wall at the cylinder's
beta_max 1.5: 4.5 % and 0.96 % at steady state).
"""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.registry import BOUNDARY, FLUID
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings

L = 1e-3
NU = 1e-6
RHO0 = 1e3
F = 2e-4
U_MAX = F * L * L / (8 * NU)  # 2.5e-5
V0 = 2.5e-5
LAYERS = 4
START_UP = (0.0225, 0.045, 0.1125, 0.225)
STEADY = 1.0


def poiseuille_series(y, t, terms=200):
    """Morris et al. (1997) Eq. (21): u(y, t) for plates at y = 0, L, body force F from rest."""
    u = F / (2 * NU) * y * (L - y)
    for n in range(terms):
        m = 2 * n + 1
        u -= 4 * F * L * L / (NU * np.pi**3 * m**3) * np.sin(m * np.pi * y / L) * np.exp(-(m * np.pi / L) ** 2 * NU * t)
    return u


def couette_series(y, t, terms=2000):
    """Morris et al. (1997) Eq. (22): u(y, t) for the plate at y = L set moving at V0 at t = 0."""
    u = V0 * y / L
    for n in range(1, terms):
        u += 2 * V0 / (n * np.pi) * (-1) ** n * np.sin(n * np.pi * y / L) * np.exp(-(n * np.pi / L) ** 2 * NU * t)
    return u


def test_series_solutions_start_from_rest():
    y = np.linspace(0.05, 0.95, 19) * L
    assert np.abs(poiseuille_series(y, 0.0)).max() < 1e-4 * U_MAX
    assert np.abs(couette_series(y, 0.0)).max() < 5e-3 * V0  # slow O(1/terms) convergence at t = 0 only
    assert poiseuille_series(np.array([0.5 * L]), 1e3)[0] == pytest.approx(U_MAX)


def channel(case: str, n_across: int, nx: int = 10, **settings) -> Solver:
    dx = L / n_across
    xs = (np.arange(nx) + 0.5) * dx
    gx, gy = np.meshgrid(xs, (np.arange(n_across) + 0.5) * dx)
    nf = gx.size
    pos, kind = [np.c_[gx.ravel(), gy.ravel()]], [np.full(nf, FLUID)]
    normal, depth, vel = [np.zeros((nf, 2))], [np.zeros(nf)], [np.zeros((nf, 2))]
    top_u = V0 if case == "couette" else 0.0
    for k in range(LAYERS):
        d = (k + 0.5) * dx
        for y, sign, u in ((-d, 1.0, 0.0), (L + d, -1.0, top_u)):
            pos.append(np.c_[xs, np.full(nx, y)])
            kind.append(np.full(nx, BOUNDARY))
            normal.append(np.tile([0.0, sign], (nx, 1)))
            depth.append(np.full(nx, d))
            vel.append(np.tile([u, 0.0], (nx, 1)))
    pos, kind, normal, depth, vel = map(np.concatenate, (pos, kind, normal, depth, vel))
    n = len(pos)
    settings = SolverSettings(
        kernel="quintic", viscosity="morris", eos="linear", h=1.1 * dx, cs=800 * U_MAX, nu=NU, rho0=RHO0,
        body_accel=(F, 0.0) if case == "poiseuille" else (0.0, 0.0),
        **({"beta_max": 10.0, "c_visc": 0.025, "euler_period": 40, "density_filter": "none"} | settings),
    )
    box = Box(lo=(0.0, -LAYERS * dx), length=(nx * dx, L + 2 * LAYERS * dx), periodic=(True, False))
    particles = Particles(pos=pos, vel=vel, rho=np.full(n, RHO0), mass=np.full(n, RHO0 * dx * dx), kind=kind,
                          normal=normal, depth=depth)
    return Solver(settings, box, particles)


def profile_errors(case: str, n_across: int, **settings):
    """Max |u_SPH - u_series| / peak over the fluid particles at each check time."""
    solver = channel(case, n_across, **settings)
    series, peak = (poiseuille_series, U_MAX) if case == "poiseuille" else (couette_series, V0)
    fluid = solver.p.kind[: solver.p.n] == FLUID
    errors = {}
    for t_check in (*START_UP, STEADY):
        while solver.time < t_check:
            solver.step()
        p = solver.p
        y = p.pos[: p.n][fluid, 1]
        u = p.vel[: p.n][fluid, 0]
        assert np.all(np.isfinite(u))
        assert np.abs(p.vel[: p.n][fluid, 1]).max() < 0.01 * peak  # stays a parallel flow
        errors[t_check] = np.abs(u - series(y, solver.time)).max() / peak
    assert solver.dt_criterion == "viscous"
    return errors


def check(errors):
    for t in START_UP:
        assert errors[t] < 0.02, f"start-up t = {t} s: error {errors[t]:.3%} of the peak velocity; all: {errors}"
    assert errors[STEADY] < 0.01, f"steady state: error {errors[STEADY]:.3%} of the peak velocity; all: {errors}"


@pytest.mark.parametrize("case", ["poiseuille", pytest.param("couette", marks=pytest.mark.slow)])
def test_start_up_profiles_20_across(case):
    check(profile_errors(case, 20))


@pytest.mark.slow
@pytest.mark.parametrize("case", ["poiseuille", "couette"])
def test_start_up_profiles_40_across(case):
    check(profile_errors(case, 40))


#: the modern scheme's pieces that act between two plates, with the numerics a cylinder run uses
#: (beta_max has no part in the Adami wall; Eq. (15)'s 0.125, which kick-drift-kick allows)
ADAMI = {"wall": "adami", "density": "delta", "delta_form": "antuono", "integrator": "kdk", "c_visc": 0.125,
         "euler_period": 10}


@pytest.mark.parametrize("integrator", ["kdk", pytest.param("kdk_one_search", marks=pytest.mark.slow)])
@pytest.mark.parametrize("case", ["poiseuille", "couette"])
def test_start_up_profiles_20_across_adami_wall(case, integrator):
    """The Adami et al. (2012) wall (wall velocity 2 u_wall - the fluid's average, pressure from the
    fluid) with kick-drift-kick and delta-SPH: no cap to tune, within 1 % at steady state; the same with the
    step that shares one neighbour search between its two sums."""
    check(profile_errors(case, 20, **(ADAMI | {"integrator": integrator})))


@pytest.mark.parametrize("case", ["poiseuille", pytest.param("couette", marks=pytest.mark.slow)])
def test_start_up_profiles_20_across_adami_wall_with_the_shift(case):
    """The modern pieces' step between the plates with the delta+-SPH shift (regularisation=shift, the walls'
    particles as neighbours): the same 1 % at steady state as without it."""
    check(profile_errors(case, 20, **(ADAMI | {"regularisation": "shift"})))
