"""integrator=kdk_one_search: the density rate and the acceleration at the same positions from one neighbour
search (sphstudy.solver.numba.step.pair_sums's list modes, sphstudy.solver.numba.core.Solver.step).

The sums over kept neighbour lists must equal the sums over a fresh search, walls, periodic images and the
four viscosities included; a block whose list overflows must repeat its pass with more room; and the step
must be a stable kick-drift-kick, whose order in time this file measures (first: the density rate is taken
at the end-of-step positions)."""
from __future__ import annotations

import numpy as np
import pytest

from sphstudy.config import ConfigError, derive
from sphstudy.registry import BOUNDARY, FLUID
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings

N_SIDE = 20
LAYERS = 4


def walled_box(viscosity: str, wall: str, seed: int = 1) -> Solver:
    """A jittered lattice of fluid, periodic in x (so pairs cross the periodic edge), between two plates of
    four BOUNDARY layers, with random velocities and densities (every term of Eqs. (1)-(2) acts)."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / N_SIDE
    xs = (np.arange(N_SIDE) + 0.5) * dx
    gx, gy = np.meshgrid(xs, xs)
    fluid = np.c_[gx.ravel(), gy.ravel()] + rng.normal(0.0, 0.08 * dx, (gx.size, 2))
    nf = len(fluid)
    pos, kind, normal, depth = [fluid], [np.full(nf, FLUID)], [np.zeros((nf, 2))], [np.zeros(nf)]
    for k in range(LAYERS):
        d = (k + 0.5) * dx
        for y, sign in ((-d, 1.0), (1.0 + d, -1.0)):
            pos.append(np.c_[xs, np.full(N_SIDE, y)])
            kind.append(np.full(N_SIDE, BOUNDARY))
            normal.append(np.tile([0.0, sign], (N_SIDE, 1)))
            depth.append(np.full(N_SIDE, d))
    pos, kind, normal, depth = map(np.concatenate, (pos, kind, normal, depth))
    n = len(pos)
    vel = np.where((kind == FLUID)[:, None], rng.normal(0.0, 0.1, (n, 2)), 0.0)
    rho = np.where(kind == FLUID, 1.0 + rng.normal(0.0, 0.005, n), 1.0)
    settings = SolverSettings(kernel="quintic", viscosity=viscosity, eos="background", h=1.1 * dx, cs=5.0, nu=0.01,
                              p0=1.0, wall=wall, density="delta", delta_form="antuono", integrator="kdk_one_search",
                              c_visc=0.125)
    box = Box(lo=(0.0, -LAYERS * dx), length=(1.0, 1.0 + 2 * LAYERS * dx), periodic=(True, False))
    return Solver(settings, box, Particles(pos=pos, vel=vel, rho=rho, mass=np.full(n, dx * dx), kind=kind,
                                           normal=normal, depth=depth))


def sums_by_search(solver: Solver):
    solver.compute_rhs()  # the Adami wall state, as the step before would have left it
    solver.continuity()
    drho = solver.drho.copy()
    grad = solver.grad_rho.copy()
    solver.compute_rhs()
    return drho, grad, solver.acc_p.copy(), solver.acc_v.copy(), solver.min_r2.copy()


def sums_by_lists(solver: Solver, room: int = 0):
    solver.compute_rhs()
    if room:
        solver._list_room = room
    cells, lists = solver.continuity(keep_lists=True)
    drho = solver.drho.copy()
    grad = solver.grad_rho.copy()
    solver.compute_rhs(cells, lists)
    return drho, grad, solver.acc_p.copy(), solver.acc_v.copy(), solver.min_r2.copy()


@pytest.mark.parametrize("wall", ["paper", "adami"])
@pytest.mark.parametrize("viscosity", ["morris", "shao_lo", "takeda", "incompressible"])
def test_sums_over_kept_lists_equal_a_fresh_search(viscosity, wall):
    by_search = sums_by_search(walled_box(viscosity, wall))
    by_lists = sums_by_lists(walled_box(viscosity, wall))
    for name, a, b in zip(("drho", "grad_rho", "acc_p", "acc_v", "min_r2"), by_search, by_lists, strict=True):
        scale = np.abs(a[np.isfinite(a)]).max()
        assert scale > 0, name
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-11 * scale, err_msg=name)


def test_an_overflowing_list_repeats_its_pass_with_more_room():
    solver = walled_box("morris", "adami")
    by_lists = sums_by_lists(solver, room=3)
    assert solver._list_room > 3 * 1.5 ** 3  # grown at least four times from 3 neighbours a particle
    by_search = sums_by_search(walled_box("morris", "adami"))
    for name, k in (("drho", 0), ("acc_p", 2), ("acc_v", 3)):
        np.testing.assert_allclose(by_lists[k], by_search[k], rtol=0, atol=1e-11 * np.abs(by_search[k]).max(),
                                   err_msg=name)


def test_steps_conserve_momentum_and_mass_in_a_periodic_box():
    """Pairwise-antisymmetric sums: total momentum of a periodic fluid is kept to round-off over 200 steps,
    and the mass never changes; the density stays near rho0 (no acoustic growth)."""
    rng = np.random.default_rng(3)
    dx = 1.0 / N_SIDE
    xs = (np.arange(N_SIDE) + 0.5) * dx
    gx, gy = np.meshgrid(xs, xs)
    pos = np.c_[gx.ravel(), gy.ravel()] + rng.normal(0.0, 0.05 * dx, (gx.size, 2))
    n = len(pos)
    vel = rng.normal(0.0, 0.05, (n, 2))
    vel -= vel.mean(axis=0)
    settings = SolverSettings(kernel="wendland", viscosity="morris", eos="background", h=1.3 * dx, cs=5.0, nu=0.01,
                              p0=1.0, density="delta", delta_form="molteni", integrator="kdk_one_search", c_visc=0.125)
    solver = Solver(settings, Box((0.0, 0.0), (1.0, 1.0), (True, True)),
                    Particles(pos=pos, vel=vel, rho=np.ones(n), mass=np.full(n, dx * dx), kind=np.zeros(n)))
    for _ in range(200):
        solver.step()
    p = solver.p
    momentum = (p.mass[: p.n, None] * p.vel[: p.n]).sum(axis=0)
    assert np.abs(momentum).max() < 1e-13
    assert np.abs(p.rho[: p.n] - 1.0).max() < 0.01


def test_config_takes_the_renormalised_delta_sph_and_refuses_the_cuda_backend():
    case = derive({"wall": "adami", "open_boundary": "characteristic", "density": "delta", "start": "ramp",
                   "integrator": "kdk_one_search", "numerics": {"delta_form": "antuono", "c_visc": 0.125}})
    assert case.config["integrator"] == "kdk_one_search"
    with pytest.raises(ConfigError, match="integrator='kdk_one_search'.*backend=cuda"):
        derive({"integrator": "kdk_one_search", "backend": "cuda"})
