"""The renormalised kernel gradient (numerics.kernel_correction=all; Bonet & Lok 1999): the compiled pass agrees
with a plain NumPy evaluation of its formula, conserves momentum (each pair's force stays antisymmetric), and
gives the pressure gradient of a linear field on a stretched lattice, but not on a randomly disordered one."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sphstudy.registry import FLUID, VISCOSITIES
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings
from sphstudy.solver.reference import eos_pressure, kernel

N_SIDE = 16
DX = 1.0 / N_SIDE


def disordered_box(viscosity="morris", correction="all", jitter=0.2, seed=5, pressure_slope=0.0) -> Solver:
    """A periodic unit box of N_SIDE^2 jittered fluid particles with a vortical flow; with ``pressure_slope`` G the
    density is set so that the linear-EOS pressure is G (x - 1/2)."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid((np.arange(N_SIDE) + 0.5) * DX, (np.arange(N_SIDE) + 0.5) * DX)
    pos = (np.c_[gx.ravel(), gy.ravel()] + rng.uniform(-jitter, jitter, (N_SIDE**2, 2)) * DX) % 1.0
    x, y = pos.T
    vel = np.c_[np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y), -np.cos(2 * np.pi * x) * np.sin(2 * np.pi * y)]
    n = len(pos)
    cs = 5.0
    rho = 1.0 + pressure_slope * (x - 0.5) / cs**2 if pressure_slope else 1.0 + 0.01 * rng.standard_normal(n)
    s = SolverSettings(kernel="quintic", viscosity=viscosity, eos="linear", h=1.2 * DX, cs=cs, nu=0.01, rho0=1.0,
                       kernel_correction=correction)
    # unequal masses where the test is about conservation (it must not rely on symmetry), equal ones for accuracy
    mass = DX * DX * (1.0 + (0.0 if pressure_slope else 0.1) * rng.uniform(-1, 1, n))
    return Solver(s, Box((0.0, 0.0), (1.0, 1.0), (True, True)),
                  Particles(pos=pos, vel=vel, rho=rho, mass=mass, kind=np.full(n, FLUID)))


def reference_corrected(solver: Solver) -> tuple[np.ndarray, np.ndarray]:
    """L_a = [sum_b V_b (x_b - x_a) (x) grad_a W_ab]^-1 and the Morris-viscosity form of the corrected Eq. (2), pair
    by pair with the minimum image, from the printed kernel (sphstudy.solver.reference)."""
    s, p = solver.settings, solver.p
    n = p.n
    pos, vel, rho, mass = p.pos[:n], p.vel[:n], p.rho[:n], p.mass[:n]
    pres = eos_pressure("linear", rho, s.rho0, s.cs, s.p0)
    d = pos[:, None, :] - pos[None, :, :]
    d -= np.round(d)
    r = np.hypot(d[..., 0], d[..., 1])
    dwdr = np.zeros_like(r)
    for a in range(n):
        for b in range(n):
            if 0 < r[a, b] < 3 * s.h:
                dwdr[a, b] = kernel("quintic", r[a, b], s.h)[1]
    with np.errstate(invalid="ignore", divide="ignore"):
        grad = np.where(r[..., None] > 0, dwdr[..., None] * d / r[..., None], 0.0)  # grad_a W_ab
    vol = mass / rho
    moment = -np.einsum("b,abi,abj->aij", vol, d, grad)
    lmat = np.linalg.inv(moment)
    lpair = 0.5 * (lmat[:, None] + lmat[None, :])
    g = np.einsum("abij,abj->abi", lpair, grad)
    coef = mass[None, :] * (pres / rho**2)[:, None] + (mass * pres / rho**2)[None, :]
    acc_p = -(coef[..., None] * g).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        f_corr = np.where(r > 0, (d * g).sum(-1) / r**2, 0.0)
    v_ab = vel[:, None, :] - vel[None, :, :]
    acc_v = (2 * s.mu / rho[:, None] * vol[None, :] * f_corr)[..., None] * v_ab
    return acc_p, acc_v.sum(axis=1)


def test_compiled_pass_matches_the_numpy_formula():
    solver = disordered_box()
    solver.compute_rhs()
    ref_p, ref_v = reference_corrected(solver)
    n = solver.p.n
    assert np.abs(solver.acc_p[:n] - ref_p).max() <= 1e-9 * np.abs(ref_p).max()
    assert np.abs(solver.acc_v[:n] - ref_v).max() <= 1e-9 * np.abs(ref_v).max()
    plain = disordered_box(correction="none")
    plain.compute_rhs()
    assert np.abs(plain.acc_p[:n] - ref_p).max() > 1e-3 * np.abs(ref_p).max()  # the correction did something


@pytest.mark.parametrize("viscosity", VISCOSITIES.names)
def test_corrected_terms_conserve_momentum(viscosity):
    solver = disordered_box(viscosity)
    solver.compute_rhs()
    p = solver.p
    force = p.mass[: p.n, None] * (solver.acc_p[: p.n] + solver.acc_v[: p.n])
    assert np.abs(force.sum(axis=0)).max() <= 1e-12 * np.abs(force).sum()


def stretched_lattice_error(correction: str, stretch: float = 2.0) -> float:
    """The error of the pressure acceleration against -grad p / rho for p = G . (x - c) on a square lattice
    stretched by ``stretch`` along y and squeezed by 1 / stretch along x (a stagnation point's arrangement),
    over the particles within 2 dx of the centre c, relative to |G|."""
    n_side = 24
    hx, hy = DX / stretch, DX * stretch
    gx, gy = np.meshgrid((np.arange(n_side) + 0.5) * hx, (np.arange(n_side) + 0.5) * hy)
    pos = np.c_[gx.ravel(), gy.ravel()]
    centre = np.array([n_side * hx / 2, n_side * hy / 2])
    slope = np.array([1.0, 0.5])
    cs = 50.0  # a density that barely varies: the volumes stay those of the lattice
    rho = 1.0 + (pos - centre) @ slope / cs**2
    n = len(pos)
    s = SolverSettings(kernel="quintic", viscosity="morris", eos="linear", h=1.2 * DX, cs=cs, nu=0.01, rho0=1.0,
                       kernel_correction=correction)
    solver = Solver(s, Box((0.0, 0.0), (n_side * hx, n_side * hy), (True, True)),
                    Particles(pos=pos, vel=np.zeros((n, 2)), rho=rho, mass=np.full(n, DX * DX),
                              kind=np.full(n, FLUID)))
    solver.compute_rhs()
    near = np.hypot(*(pos - centre).T) < 2 * DX
    exact = -slope[None, :] / rho[:, None]
    return float(np.abs(solver.acc_p[:n] - exact)[near].max() / np.hypot(*slope))


def test_correction_restores_the_pressure_gradient_on_a_stretched_lattice():
    """Stretched by 2 (h = 0.6 of the spacing along y): measured, the plain gradient 14 % off (the lattice's moment
    matrix departs from I), the corrected one 4e-5: where the arrangement is stretched but regular the
    correction is what it is for."""
    plain, corrected = stretched_lattice_error("none"), stretched_lattice_error("all")
    assert plain > 0.05
    assert corrected < 0.05 * plain, (plain, corrected)


def test_correction_does_not_remove_the_error_of_disorder():
    """On a randomly jittered arrangement (0.25 dx) the symmetric pair form keeps its zeroth-order error,
    2 P_a sum_b V_b L_ab grad W_ab, which the moment matrix does not touch: the corrected pressure term of a linear
    field is no closer to -grad p / rho than the plain one (within 30 %).  Disorder is the shift's to remove."""
    errors = {}
    for correction in ("none", "all"):
        solver = disordered_box(correction=correction, jitter=0.25, pressure_slope=1.0)
        solver.compute_rhs()
        p = solver.p
        near = np.abs(p.pos[: p.n, 0] - 0.5) < 0.1
        exact = np.c_[-1.0 / p.rho[: p.n], np.zeros(p.n)]
        errors[correction] = np.abs(solver.acc_p[: p.n] - exact)[near].mean()
    assert 0.7 < errors["all"] / errors["none"] < 1.3, errors


def test_settings_refuse_an_unknown_correction():
    with pytest.raises(ValueError, match="kernel_correction"):
        dataclasses.replace(disordered_box().settings, kernel_correction="some")
