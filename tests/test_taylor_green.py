"""Taylor-Green vortex in a periodic unit box at Re = U L / nu = 100.

u = U sin(2 pi x) cos(2 pi y), v = -U cos(2 pi x) sin(2 pi y), U = 1, nu = 0.01: the velocity
decays as exp(-8 pi^2 nu t), the kinetic energy as exp(-16 pi^2 nu t), so the amplitude halves at
t = ln 2 / (8 pi^2 nu) = 0.878.  Background EOS, paper Eq. (5), cs = 10 U, P0 = 0.5 rho0 U^2
(the smallest value that keeps the initial pressure positive: larger P0 was measured worse),
initial density from the analytic pressure through the EOS; quintic spline, h = 1.1 dx, Morris
viscosity.  The effective decay rate -ln(KE(t)/KE(0)) / t must be within 5% of 16 pi^2 nu.

Finding (measured; how, in the commit message that added this text): the right-hand side on the initial lattice
matches the analytic -grad p / rho + nu lap u (pressure term within 2.9% at 50 x 50, 1.6% at
100 x 100; viscous term within 0.9%; test below), and the step sequence has no leak (the CFL
criterion binds throughout, dt = 0.25 h / Cs constant; the first step is Euler from vel_prev = v0).
The loss is the known weakness of plain WCSPH: the flow itself stretches the particle arrangement
at the hyperbolic stagnation points (spacing exp(-2 pi U t) dx along the compressive direction:
0.5 dx by t = 0.11), the kernel sums on that anisotropic arrangement report a spurious compression
(mean density +2.2% at t = 0.15) and the pressure term brakes the vortex.  The energy goes out of
the Taylor-Green mode itself (its amplitude decays 2.0x too fast at t = 0.15, while the energy
outside the mode is only 4-16% of the total).  Budget at 50 x 50 (sum over steps of dt m v . a):
by t = 0.15 the pressure term has taken 0.039 of the kinetic energy (0.5 at t = 0) into that
compression, as much as viscosity (0.051; analytic loss 0.053); by t = 0.30 it has given most
of it back (net 0.010) as particle-scale motion, which the Morris term dissipates: viscous work
0.180 against the analytic 0.094, and 0.237 against 0.188 at T_HALF.  With the shift the
pressure work stays below 0.0003 and the viscous work matches the analytic loss to 0.1%.
Decay rate / analytic at t = 0.15, 0.29, 0.44, 0.59, 0.73, 0.88 (plain, P0 = 0.5): 1.79, 3.12,
2.84, 2.55, 2.39, 2.25 at 50 x 50 and 1.79, 3.16, 2.97, 2.69, 2.49, 2.33 at 100 x 100 (no
convergence); worse with larger P0 (P0 = 5: 3.45-5.30) or Cs (Cs = 20: 2.93-4.68), with the
Wendland kernel at h = 1.3 dx (3.34-4.46) and the quintic at h = 1.0 dx (3.00-3.98); the quintic at
h = 1.3 dx pairs (closest distance 0.06 dx) and still decays 1.10-2.03x too fast. The default suite
checks the paper's method over the first stage (t <= 0.08, KE down by 12%), where the arrangement
is still regular, and marks it xfail to T_HALF.

With the optional particle shift (SolverSettings(shifting="fickian"), shift_coef = 16;
sphstudy.solver.shifting) the closest distance stays above 0.84 dx and the decay rate is within
0.5% of the analytic one up to T_HALF: 0.998-1.000 at 50 x 50, 0.996-1.000 at 100 x 100.
shift_coef = 4 (Sun et al.'s value, see the module) leaves 1.26 at t = 0.15; 8 gives 1.05;
64 is unstable (energy gain).  With the shift, Cs = 20 gives 1.004-1.006 and P0 = 5 1.03-1.05;
the Wendland kernel at h = 1.3 dx needs a smaller coefficient (16 is unstable, 8 gives 1.10).
"""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.registry import FLUID
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings

U = 1.0
NU = 0.01  # Re = 100
CS = 10.0 * U
RATE = 16 * np.pi**2 * NU  # kinetic-energy decay rate
T_HALF = np.log(2) / (8 * np.pi**2 * NU)


def taylor_green(n: int, **settings) -> Solver:
    """The vortex on an n x n lattice; ``settings`` override SolverSettings fields."""
    dx = 1.0 / n
    gx, gy = np.meshgrid((np.arange(n) + 0.5) * dx, (np.arange(n) + 0.5) * dx)
    pos = np.c_[gx.ravel(), gy.ravel()]
    x, y = pos.T
    k = 2 * np.pi
    vel = np.c_[U * np.sin(k * x) * np.cos(k * y), -U * np.cos(k * x) * np.sin(k * y)]
    p = 0.25 * U * U * (np.cos(2 * k * x) + np.cos(2 * k * y))  # analytic pressure, rho0 = 1
    rho = 1.0 + p / CS**2
    # the paper's modified Verlet as these tests measured it: an Euler step every 40 steps, Eq. (15)'s
    # 0.125, no density filter (the cylinder's defaults differ; a keyword overrides any of them)
    settings = {"euler_period": 40, "c_visc": 0.125, "density_filter": "none", "p0": 0.5 * U * U, **settings}
    s = SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=1.1 * dx, cs=CS, nu=NU,
                       rho0=1.0, **settings)
    m = len(pos)
    return Solver(s, Box((0.0, 0.0), (1.0, 1.0), (True, True)),
                  Particles(pos=pos, vel=vel, rho=rho, mass=np.full(m, dx * dx), kind=np.full(m, FLUID)))


def decay_rates(n: int, t_end: float, checks: int = 8, **settings):
    """Effective KE decay rate -ln(KE/KE0)/t, relative to 16 pi^2 nu, at ``checks`` times in (t_end/4, t_end]."""
    solver = taylor_green(n, **settings)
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


def test_rhs_matches_analytic_on_initial_lattice():
    """One evaluation of Eq. (2) on the initial lattice against -grad p / rho + nu lap u of the
    analytic field, and Eq. (1) against div u = 0: a wrong sign, factor or kernel normalisation
    would show here long before the decay rate."""
    solver = taylor_green(50)
    p = solver.p
    solver.compute_rhs()
    x, y = p.pos[: p.n].T
    k = 2 * np.pi
    grad_p = -np.pi * U * U * np.c_[np.sin(2 * k * x), np.sin(2 * k * y)]
    lap_u = -2 * k * k * p.vel[: p.n]

    def rel(a, b):
        return np.linalg.norm(a - b) / np.linalg.norm(b)

    assert rel(solver.acc_p[: p.n], -grad_p / p.rho[: p.n, None]) < 0.04  # measured 0.029
    assert rel(solver.acc_v[: p.n], NU * lap_u) < 0.015  # measured 0.009
    assert np.sqrt(np.mean(solver.drho[: p.n] ** 2)) < 1e-4 * k * U  # measured 4.7e-5 k U


def test_early_decay_rate_50x50():
    check(decay_rates(50, 0.08, checks=4))


@pytest.mark.xfail(strict=True, reason="plain WCSPH loses the lattice at the stagnation points (see module doc)")
def test_plain_decay_rate_until_amplitude_halves_50x50():
    check(decay_rates(50, T_HALF))


def test_shifted_decay_rate_until_amplitude_halves_50x50():
    check(decay_rates(50, T_HALF, shifting="fickian"), tol=0.01)


@pytest.mark.slow
def test_shifted_decay_rate_until_amplitude_halves_100x100():
    """The acceptance item: within 5% up to the halved amplitude at 100 x 100 (measured within 0.5%)."""
    check(decay_rates(100, T_HALF, shifting="fickian"))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="plain WCSPH loses the lattice at the stagnation points (see module doc)")
def test_plain_decay_rate_until_amplitude_halves_100x100():
    check(decay_rates(100, T_HALF))


#: the modern scheme's pieces that act in a periodic box (kick-drift-kick, delta-SPH; the wall, open
#: boundaries and ramp have nothing to act on), with Eq. (15)'s coefficient that kick-drift-kick allows
MODERN = {"integrator": "kdk", "density": "delta", "delta_form": "antuono", "c_visc": 0.125, "euler_period": 1}


@pytest.mark.parametrize("integrator", ["kdk", pytest.param("kdk_one_search", marks=pytest.mark.slow)])
def test_modern_scheme_with_shifting_decay_rate_until_amplitude_halves_50x50(integrator):
    """Measured 0.998-1.000 of the analytic rate at 50 x 50, with either kick-drift-kick step."""
    check(decay_rates(50, T_HALF, shifting="fickian", **(MODERN | {"integrator": integrator})), tol=0.01)


@pytest.mark.xfail(strict=True, reason="kick-drift-kick and delta-SPH do not keep the lattice at the stagnation "
                                       "points either: measured 2.1-3.0x the analytic rate without the shift")
def test_modern_scheme_without_shifting_decay_rate_until_amplitude_halves_50x50():
    check(decay_rates(50, T_HALF, **MODERN))


@pytest.mark.parametrize("correction", ["none", pytest.param("taylor", marks=pytest.mark.slow)])
def test_modern_scheme_with_regularisation_shift_decay_rate_until_amplitude_halves_50x50(correction):
    """regularisation=shift (the delta+-SPH shift inside kick-drift-kick's drift): measured 0.997-0.998 of the
    analytic rate up to T_HALF without the Taylor correction and 0.992-0.995 with it (docs/numerics.md)."""
    check(decay_rates(50, T_HALF, regularisation="shift", shift_correction=correction, **MODERN), tol=0.01)


@pytest.mark.slow
def test_modern_bundle_without_background_pressure_decay_rate_until_amplitude_halves_50x50():
    """The modern bundle's pieces with its beta 0 and the plain shift (numerics.shift_mean=kept; the bundle's own
    shift less its mean is the default suite's test below)."""
    check(decay_rates(50, T_HALF, regularisation="shift", p0=0.0, **MODERN), tol=0.01)


def test_the_shift_less_its_mean_decay_rate_until_amplitude_halves_50x50():
    """numerics.shift_mean=removed, P0 = 0: measured 0.996-0.999 of the analytic rate (docs/numerics.md)."""
    check(decay_rates(50, T_HALF, regularisation="shift", p0=0.0, shift_mean="removed", **MODERN), tol=0.01)


@pytest.mark.slow
def test_the_shift_less_its_mean_decay_rate_until_amplitude_halves_100x100():
    """The modern bundle's shift (numerics.shift_mean=removed), P0 = 0, at 100 x 100: measured 0.998-0.999."""
    check(decay_rates(100, T_HALF, regularisation="shift", p0=0.0, shift_mean="removed", **MODERN), tol=0.01)


@pytest.mark.slow
def test_the_shift_less_its_mean_velocity_error_converges_at_second_order():
    """numerics.shift_mean=removed, P0 = 0: the velocity error at T_HALF measured 0.0064 at 50 x 50 and 0.0012 at
    100 x 100, an observed order of 2.4 (the plain shift's 1.79)."""
    errors = [velocity_error(n, regularisation="shift", p0=0.0, shift_mean="removed", **MODERN) for n in (50, 100)]
    assert np.log2(errors[0] / errors[1]) > 2.0, errors


def test_transport_velocity_decay_rate_until_amplitude_halves_50x50():
    """regularisation=tvf at its default p_b = 16 rho0 Cs^2, no rest pressure: measured 0.997-1.009 of the analytic
    rate; at Adami et al.'s p_b = rho0 Cs^2 1.42-1.91, at 8 1.017-1.064 (docs/numerics.md)."""
    check(decay_rates(50, T_HALF, regularisation="tvf", p0=0.0, **MODERN), tol=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("regularisation,tol", [("shift", 0.01), ("tvf", 0.05)])
def test_regularised_decay_rate_without_background_pressure_100x100(regularisation, tol):
    """Measured: the shift 0.996-0.997, the transport velocity 1.003-1.038 (its early decay is too fast)."""
    check(decay_rates(100, T_HALF, regularisation=regularisation, p0=0.0, **MODERN), tol=tol)


@pytest.mark.slow
@pytest.mark.parametrize("correction", ["none", "taylor"])
def test_modern_scheme_with_regularisation_shift_decay_rate_until_amplitude_halves_100x100(correction):
    check(decay_rates(100, T_HALF, regularisation="shift", shift_correction=correction, **MODERN), tol=0.01)


def velocity_error(n: int, **settings) -> float:
    """rms |u - u_exact| over the amplitude at T_HALF, on an n x n lattice."""
    solver = taylor_green(n, **settings)
    while solver.time < T_HALF:
        solver.step()
    p = solver.p
    x, y = p.pos[: p.n].T
    k = 2 * np.pi
    amp = U * np.exp(-8 * np.pi**2 * NU * solver.time)
    exact = np.c_[amp * np.sin(k * x) * np.cos(k * y), -amp * np.cos(k * x) * np.sin(k * y)]
    return float(np.sqrt(np.mean(((p.vel[: p.n] - exact) ** 2).sum(axis=1))) / amp)


@pytest.mark.slow
@pytest.mark.parametrize("p0", [0.5 * U * U, 0.0])
def test_regularised_velocity_error_converges_in_dx(p0):
    """regularisation=shift: the velocity error at T_HALF falls with dx at an observed order above 1.3 from 50 x 50
    to 100 x 100 (measured 0.0081 and 0.0026, order 1.64; without a background pressure, the bundle's, 0.0077 and
    0.0022, order 1.79); without the shift it does not fall (0.39 and 0.42)."""
    errors = [velocity_error(n, regularisation="shift", p0=p0, **MODERN) for n in (50, 100)]
    assert np.log2(errors[0] / errors[1]) > 1.3, errors


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the transport velocity's error does not fall with dx: measured 0.0060 at "
                                       "50 x 50 and 0.0092 at 100 x 100 (docs/numerics.md)")
def test_transport_velocity_error_converges_in_dx():
    errors = [velocity_error(n, regularisation="tvf", p0=0.0, **MODERN) for n in (50, 100)]
    assert np.log2(errors[0] / errors[1]) > 1.3, errors
