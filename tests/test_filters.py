"""Shepard density re-initialisation (Colagrossi and Landrini 2003)."""
import numpy as np
import pytest
from _lattice import lattice

from sphstudy.registry import BOUNDARY, FLUID
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings


@pytest.mark.parametrize("kernel", ["cubic", "wendland", "quintic"])
def test_shepard_smooths_noise_and_keeps_uniform_density(kernel):
    """On a jittered periodic lattice, a noisy density field is smoothed (its spread falls by more
    than 2x) with its mean kept; a uniform density is returned unchanged to round-off."""
    n, dx = 24, 1.0 / 24
    pos = lattice(n, dx, jitter=0.05)
    rng = np.random.default_rng(1)
    rho = 1.0 + 0.05 * rng.standard_normal(len(pos))
    box = Box((0.0, 0.0), (1.0, 1.0), (True, True))
    settings = SolverSettings(kernel=kernel, viscosity="morris", eos="background", h=1.2 * dx, cs=10.0, nu=0.01,
                              p0=1.0, density_filter="shepard", density_filter_period=1)
    p = Particles(pos=pos, vel=np.zeros_like(pos), rho=rho.copy(), mass=np.full(len(pos), dx * dx),
                  kind=np.zeros(len(pos)))
    solver = Solver(settings, box, p)
    solver.filter_density()
    assert np.mean(p.rho) == pytest.approx(np.mean(rho), rel=2e-3)
    assert np.std(p.rho) < np.std(rho) / 2
    assert np.array_equal(solver.rho_prev[: p.n], p.rho[: p.n])
    p.rho[:] = 1.03
    solver.filter_density()
    assert np.allclose(p.rho[: p.n], 1.03, rtol=1e-12)


@pytest.mark.parametrize("kernel", ["cubic", "wendland", "quintic"])
def test_summation_recovers_the_density_of_the_positions(kernel):
    """A periodic lattice squeezed by 5 % in each direction with a noisy density field: summation
    returns m / dx'^2, the density the positions imply (what Eq. (1) alone can lose)."""
    n, dx, squeeze = 24, 1.0 / 24, 0.95
    pos = lattice(n, dx * squeeze)
    rho = 1.0 + 0.05 * np.random.default_rng(1).standard_normal(len(pos))
    settings = SolverSettings(kernel=kernel, viscosity="morris", eos="background", h=1.2 * dx * squeeze, cs=10.0,
                              nu=0.01, p0=1.0, density_filter="summation", density_filter_period=1)
    p = Particles(pos=pos, vel=np.zeros_like(pos), rho=rho, mass=np.full(len(pos), dx * dx), kind=np.zeros(len(pos)))
    solver = Solver(settings, Box((0.0, 0.0), (n * dx * squeeze,) * 2, (True, True)), p)
    solver.filter_density()
    # lattice sums carry a kernel-dependent error of a few per cent; the noise is gone and the level
    # is the squeezed lattice's, not Eq. (1)'s mean of 1.0
    assert np.allclose(p.rho[: p.n], 1.0 / squeeze**2, rtol=0.03)
    assert np.std(p.rho[: p.n]) < 1e-10


def test_filter_off_keeps_continuity_density():
    n, dx = 16, 1.0 / 16
    pos = lattice(n, dx, jitter=0.05)
    rho = np.full(len(pos), 1.02)
    settings = SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=1.1 * dx, cs=10.0, nu=0.01,
                              p0=1.0, dt_fixed=1e-5)
    p = Particles(pos=pos, vel=np.zeros_like(pos), rho=rho.copy(), mass=np.full(len(pos), dx * dx),
                  kind=np.zeros(len(pos)))
    solver = Solver(settings, Box((0.0, 0.0), (1.0, 1.0), (True, True)), p)
    for _ in range(3):
        solver.step()
    assert np.allclose(p.rho[: p.n], 1.02, atol=1e-3)  # only Eq. (1) acts: no jump to the summation value


@pytest.mark.parametrize("kernel", ["cubic", "quintic"])
def test_body_density_fluid_average_matches_a_numpy_shepard_average(kernel):
    """With body_density='fluid_average' every BOUNDARY particle takes sum_f m_f W / sum_f V_f W over
    its FLUID neighbours (checked against a direct NumPy sum with the reference kernels), its Eq. (1)
    rate is zeroed, and the fluid's own density and rates are untouched."""
    from sphstudy.registry import BOUNDARY, FLUID
    from sphstudy.solver.reference import kernel as ref_kernel

    n, dx = 20, 1.0 / 20
    pos = lattice(n, dx, jitter=0.05, seed=4)
    rng = np.random.default_rng(5)
    rho = 1.0 + 0.03 * rng.standard_normal(len(pos))
    kind = np.where(pos[:, 1] < 4 * dx, BOUNDARY, FLUID)  # a wall band at the bottom of a periodic box
    vel = np.where(kind[:, None] == FLUID, rng.normal(0, 0.1, pos.shape), 0.0)
    box = Box((0.0, 0.0), (1.0, 1.0), (True, True))
    common = dict(kernel=kernel, viscosity="morris", eos="background", h=1.1 * dx, cs=10.0, nu=0.01, p0=1.0)
    mass = np.full(len(pos), dx * dx)

    def make(mode):
        p = Particles(pos=pos.copy(), vel=vel.copy(), rho=rho.copy(), mass=mass.copy(), kind=kind.copy())
        return Solver(SolverSettings(**common, body_density=mode), box, p)

    plain, averaged = make("continuity"), make("fluid_average")
    plain.compute_rhs()
    averaged.compute_rhs()
    support = averaged.settings.support
    wall = np.nonzero(kind == BOUNDARY)[0]
    fluid = np.nonzero(kind == FLUID)[0]
    expected = rho.copy()
    for b in wall:
        d = pos[fluid] - pos[b]
        d -= np.round(d)  # periodic unit box
        r = np.hypot(d[:, 0], d[:, 1])
        near = r < support
        if near.any():
            w = np.array([ref_kernel(kernel, x, 1.1 * dx)[0] for x in r[near]])
            expected[b] = (mass[fluid][near] * w).sum() / (mass[fluid][near] / rho[fluid][near] * w).sum()
    got = averaged.p.rho[: len(pos)]
    np.testing.assert_allclose(got[wall], expected[wall], rtol=1e-12)
    assert np.any(np.abs(expected[wall] - rho[wall]) > 1e-3)  # the test moved something
    assert np.all(averaged.drho[wall] == 0.0)
    np.testing.assert_array_equal(got[fluid], rho[fluid])
    np.testing.assert_allclose(averaged.drho[fluid], plain.drho[fluid], rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("normalise,target,source", [(False, FLUID, -1), (True, FLUID, -1), (True, BOUNDARY, FLUID)])
def test_the_numba_walk_gives_the_row_functions_bits(normalise, target, source):
    """The numba engine's block walk of the kernel sums (sphstudy.solver.numba.density_pass) and the row function the
    CUDA engine runs (sphstudy.solver.filters.kernel_sum_density_row, here on the CPU) agree to the last bit: the
    summation, the Shepard filter and the wall's fluid average, on a jittered box with a wall layer, periodic across
    the stream as the stream scene is; where a periodic edge crosses a row of cells (x here, in neither scene) the
    two walks add a row's two pieces in another order, a difference of one unit in the last place."""
    from sphstudy.solver.cells import CELL_REACH, build_cells, gather_sorted
    from sphstudy.solver.filters import kernel_sum_density_by_rows
    from sphstudy.solver.numba.density_pass import kernel_sum_density

    rng = np.random.default_rng(4)
    n1 = 24
    dx = 1.0 / n1
    g = (np.arange(n1) + 0.5) * dx
    gx, gy = np.meshgrid(g, g)
    pos = (np.c_[gx.ravel(), gy.ravel()] + rng.uniform(-0.2, 0.2, (n1 * n1, 2)) * dx) % 1.0
    kind = np.where(pos[:, 1] < 4 * dx, BOUNDARY, FLUID).astype(np.int8)
    n = len(pos)
    s = SolverSettings(kernel="quintic", viscosity="morris", eos="linear", h=1.2 * dx, cs=10.0, nu=0.01)
    solver = Solver(s, Box((0.0, 0.0), (1.0, 1.0), (False, True)),
                    Particles(pos=pos, vel=np.zeros((n, 2)), rho=1.0 + 0.01 * rng.standard_normal(n),
                              mass=dx * dx * (1.0 + 0.1 * rng.uniform(-1, 1, n)), kind=kind))
    p = solver.p
    order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, solver._lo, solver._ncell, solver._cell_size)
    fields, skind, _wall = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth, 1, s.rho0,
                                         s.cs, s.p0)
    outs = []
    for walk in (kernel_sum_density, kernel_sum_density_by_rows):
        out = np.full(p.n, -1.0)
        walk(fields, skind, cell_start, cell_sorted, solver._ncell, CELL_REACH, solver._periodic, solver._len, 3,
             s.h, s.support, order, out, normalise, target, source)
        outs.append(out)
    assert (outs[1][kind == target] > 0.5).all() and (outs[1][kind != target] == -1.0).all()
    np.testing.assert_array_equal(outs[0], outs[1])
