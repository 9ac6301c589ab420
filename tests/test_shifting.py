"""Fickian particle shifting (Sun et al. 2017, after Lind et al. 2012), an option off by default."""
import numpy as np
import pytest
from _lattice import lattice

from sphstudy.registry import BOUNDARY, FLUID, INFLOW, OUTFLOW
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings


def make(pos, dx, kind=None, **kw):
    m = len(pos)
    vel = np.tile([1.0, 0.0], (m, 1))  # |u|max = 1 sets D; uniform, so the pair forces vanish
    settings = SolverSettings(kernel=kw.pop("kernel", "quintic"), viscosity="morris", eos="background", h=1.1 * dx,
                              cs=10.0, nu=0.01, p0=1.0, **kw)
    p = Particles(pos=pos.copy(), vel=vel, rho=np.ones(m), mass=np.full(m, dx * dx),
                  kind=np.full(m, FLUID) if kind is None else kind)
    return Solver(settings, Box((0.0, 0.0), (1.0, 1.0), (True, True)), p)


def test_off_by_default_and_names_checked():
    assert SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=0.1, cs=10.0,
                          nu=0.01).shifting == "none"
    with pytest.raises(ValueError, match="shifting"):
        SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=0.1, cs=10.0, nu=0.01,
                       shifting="lind")


@pytest.mark.parametrize("kernel", ["cubic", "wendland", "quintic"])
def test_regular_lattice_is_not_shifted(kernel):
    """grad C = 0 on a regular periodic lattice: the shift is round-off."""
    n, dx = 20, 1.0 / 20
    solver = make(lattice(n, dx), dx, kernel=kernel, shifting="fickian")
    solver.dt = 0.25 * solver.settings.h / solver.settings.cs
    before = solver.p.pos.copy()
    solver.shift_particles()
    assert np.abs(solver.p.pos - before).max() < 1e-12 * dx


def test_shift_restores_a_disordered_lattice():
    """Repeated shifts (no flow) move a jittered lattice back towards uniform spacing: the smallest
    pair distance grows and the spread of the kernel-sum concentration falls, with the mean kept."""
    n, dx = 20, 1.0 / 20
    solver = make(lattice(n, dx, jitter=0.15), dx, shifting="fickian")
    solver.dt = 0.25 * solver.settings.h / solver.settings.cs
    p = solver.p

    def spread():
        solver.compute_rhs()
        d = np.sqrt(solver.min_r2[: p.n].min()) / dx
        return d, p.pos[: p.n].mean(axis=0)

    d0, mean0 = spread()
    for _ in range(60):
        solver.shift_particles()
    d1, mean1 = spread()
    assert d1 > d0 + 0.2 and d1 > 0.8, (d0, d1)
    assert np.allclose(mean0, mean1, atol=1e-3)  # the shift is antisymmetric pairwise: no net drift


def test_only_fluid_moves():
    n, dx = 20, 1.0 / 20
    pos = lattice(n, dx, jitter=0.15)
    kind = np.full(len(pos), FLUID)
    kind[::3] = BOUNDARY
    solver = make(pos, dx, kind=kind, shifting="fickian")
    solver.dt = 0.25 * solver.settings.h / solver.settings.cs
    before = solver.p.pos.copy()
    solver.shift_particles()
    moved = np.abs(solver.p.pos - before).max(axis=1) > 0
    assert not moved[kind == BOUNDARY].any()
    assert moved[kind == FLUID].mean() > 0.9
    # the shift per step is capped at shift_cap * h
    assert np.abs(solver.p.pos - before).max() <= solver.settings.shift_cap * solver.settings.h * (1 + 1e-12)


def test_default_step_does_not_shift():
    """shifting="none" leaves the step as it was: identical positions with the option's coefficient changed."""
    n, dx = 16, 1.0 / 16
    pos = lattice(n, dx, jitter=0.1)
    a = make(pos, dx, dt_fixed=1e-4)
    b = make(pos, dx, dt_fixed=1e-4, shift_coef=100.0)
    c = make(pos, dx, dt_fixed=1e-4, shifting="fickian")
    for _ in range(3):
        a.step()
        b.step()
        c.step()
    assert np.array_equal(a.p.pos, b.p.pos)
    assert not np.allclose(a.p.pos, c.p.pos, rtol=0, atol=1e-9)


def test_fluid_next_to_open_boundary_buffers_is_not_shifted():
    """FLUID particles with an INFLOW or OUTFLOW particle in their support keep their place (a
    shift would push them into the buffer's gap); those further away are shifted as usual."""
    n, dx = 20, 1.0 / 20
    pos = lattice(n, dx, jitter=0.15)
    x = pos[:, 0]
    kind = np.full(len(pos), FLUID)
    kind[x < 0.15] = INFLOW
    kind[x > 0.85] = OUTFLOW
    solver = make(pos, dx, kind=kind, shifting="fickian")
    solver.dt = 0.25 * solver.settings.h / solver.settings.cs
    before = solver.p.pos.copy()
    solver.shift_particles()
    moved = np.abs(solver.p.pos - before).max(axis=1) > 0
    d = pos[:, None, :] - pos[None, kind != FLUID, :]
    d -= np.round(d)  # periodic unit box
    to_buffer = np.sqrt((d ** 2).sum(axis=2)).min(axis=1)
    support = solver.settings.support
    near = (kind == FLUID) & (to_buffer < support * 0.999)
    far = (kind == FLUID) & (to_buffer > support * 1.001)
    assert near.any() and far.any()
    assert not moved[near].any()
    assert not moved[kind != FLUID].any()
    assert moved[far].mean() > 0.9


# -- regularisation=shift: the delta+-SPH shift inside the drift (sphstudy.solver.shifting.delta_plus_shift) -------

def _shift_of(solver):
    """The shift ``regularise`` applies, and the fields before it."""
    p = solver.p
    solver.dt = 0.25 * solver.settings.h / solver.settings.cs
    before = (p.pos[: p.n].copy(), p.rho[: p.n].copy(), p.vel[: p.n].copy())
    solver.regularise()
    return p.pos[: p.n] - before[0], before


def _within_support(pos, of, support):
    """True where a particle has one of the particles ``of`` closer than ``support`` (the unit box, periodic)."""
    d = pos[:, None, :] - pos[None, of, :]
    d -= np.round(d)
    return (np.hypot(d[..., 0], d[..., 1]) < support).any(axis=1)


def _sparse_layer(kind_value, xs, ys, dx):
    """A layer of particles of one kind on every other point of a lattice: a concentration gap the raw
    shift would fill by moving the fluid into it."""
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel()])[::2]
    return pts, np.full(len(pts), kind_value)


def _fluid_over_a_wall(dx, n, sparse):
    """Fluid above a wall at y = 0.2 (four layers, normals up), the wall on every lattice point or, with ``sparse``,
    on every other one."""
    fluid = lattice(n, dx, jitter=0.1)
    fluid[:, 1] = fluid[:, 1] * 0.8 + 0.2
    wall, wall_kind = _sparse_layer(BOUNDARY, (np.arange(n) + 0.5) * dx, 0.2 - (np.arange(4) + 0.5) * dx, dx)
    if not sparse:
        gx, gy = np.meshgrid((np.arange(n) + 0.5) * dx, 0.2 - (np.arange(4) + 0.5) * dx, indexing="ij")
        wall = np.column_stack([gx.ravel(), gy.ravel()])
        wall_kind = np.full(len(wall), BOUNDARY)
    pos = np.vstack([fluid, wall])
    kind = np.r_[np.full(len(fluid), FLUID), wall_kind]
    return pos, kind


def _over_wall_solver(pos, kind, dx, **kw):
    s = make(pos, dx, kind=kind, **kw)
    s.p.normal[: len(pos)][kind == BOUNDARY] = (0.0, 1.0)
    return s


def test_shift_wall_rules():
    """Fluid above a wall of half the fluid's particle density: the raw shift (shifting=fickian) moves some fluid
    toward the wall, into the gap.  shift_wall=free keeps that move (the same shift as the raw one, but for the
    cap); shift_wall=no_inward removes it, so no fluid with the wall in its support moves toward the wall, while
    the fluid further up still moves."""
    n, dx = 20, 1.0 / 20
    pos, kind = _fluid_over_a_wall(dx, n, sparse=True)
    raw, _ = _shift_of_fickian(_over_wall_solver(pos, kind, dx, shifting="fickian"))
    free, _ = _shift_of(_over_wall_solver(pos, kind, dx, regularisation="shift"))
    rule, _ = _shift_of(_over_wall_solver(pos, kind, dx, regularisation="shift", shift_wall="no_inward"))
    near = (kind == FLUID) & _within_support(pos, kind == BOUNDARY, 3.3 * dx)
    assert raw[near, 1].min() < -1e-4 * dx  # the test can fail: the raw shift points into the wall
    assert np.allclose(free, raw, atol=1e-15)
    assert rule[near, 1].min() >= -1e-15
    assert np.abs(rule[(kind == FLUID) & ~near]).max() > 0
    assert not np.abs(rule[kind == BOUNDARY]).any()


def test_free_shift_pushes_fluid_off_a_full_wall():
    """Beside a wall on the fluid's own lattice, a fluid particle half a spacing too close to the wall is shifted
    away from it: the wall particles in its support keep the fluid off the wall without a rule."""
    n, dx = 20, 1.0 / 20
    pos, kind = _fluid_over_a_wall(dx, n, sparse=False)
    pos[kind == FLUID] = lattice(n, dx)[kind[: n * n] == FLUID] * [1.0, 0.8] + [0.0, 0.2]
    low = np.flatnonzero(kind == FLUID)[np.argmin(pos[kind == FLUID, 1])]
    pos[low, 1] -= 0.5 * dx
    shift, _ = _shift_of(_over_wall_solver(pos, kind, dx, regularisation="shift"))
    assert shift[low, 1] > 0.1 * np.abs(shift).max()


def _shift_of_fickian(solver):
    p = solver.p
    solver.dt = 0.25 * solver.settings.h / solver.settings.cs
    before = p.pos[: p.n].copy()
    solver.shift_particles()
    return p.pos[: p.n] - before, None


@pytest.mark.parametrize("shift_mean", ["kept", "removed"])
def test_buffers_are_neighbours_and_the_shift_does_not_cross_into_them(shift_mean):
    """Fluid between an inflow buffer (left) and an outflow buffer (right) at half the fluid's particle density:
    the fluid beside them is shifted (the old rule switched it off there), but never upstream into the inflow nor
    downstream into the outflow."""
    n, dx = 20, 1.0 / 20
    fluid = lattice(n, dx, jitter=0.1)
    fluid[:, 0] = fluid[:, 0] * 0.6 + 0.2
    ys = (np.arange(n) + 0.5) * dx
    inflow, in_kind = _sparse_layer(INFLOW, 0.2 - (np.arange(4) + 0.5) * dx, ys, dx)
    outflow, out_kind = _sparse_layer(OUTFLOW, 0.8 + (np.arange(4) + 0.5) * dx, ys, dx)
    pos = np.vstack([fluid, inflow, outflow])
    kind = np.r_[np.full(len(fluid), FLUID), in_kind, out_kind]
    shift, _ = _shift_of(make(pos, dx, kind=kind, regularisation="shift", shift_mean=shift_mean))
    fl = kind == FLUID
    near_in = fl & _within_support(pos, kind == INFLOW, 3.3 * dx)
    near_out = fl & _within_support(pos, kind == OUTFLOW, 3.3 * dx)
    assert shift[near_in, 0].min() >= 0.0 and shift[near_out, 0].max() <= 0.0
    assert np.abs(shift[near_in, 1]).max() > 0 and np.abs(shift[near_out, 1]).max() > 0
    assert not np.abs(shift[~fl]).any()


def test_taylor_correction_is_exact_for_linear_fields():
    """shift_correction=taylor: a shifted particle's density and velocity become phi + delta r . grad phi with the
    renormalised gradient, exact for a linear field at every particle, those at the edge of the fluid included."""
    n, dx = 20, 1.0 / 20
    pos = lattice(n, dx, jitter=0.1)
    s = make(pos, dx, regularisation="shift", shift_correction="taylor")
    s.box = Box((0.0, 0.0), (1.0, 1.0), (False, False))
    s = Solver(s.settings, s.box, s.p)
    x, y = pos.T
    s.p.rho[:] = 1.0 + 0.01 * x + 0.02 * y
    s.p.vel[:] = np.c_[1.0 + 0.3 * x - 0.2 * y, 0.1 * x + 0.5 * y]
    shift, (pos0, rho0, vel0) = _shift_of(s)
    assert np.abs(shift).max() > 1e-4 * dx
    assert np.allclose(s.p.rho - rho0, 0.01 * shift[:, 0] + 0.02 * shift[:, 1], rtol=1e-9, atol=1e-15)
    expect_u = np.c_[0.3 * shift[:, 0] - 0.2 * shift[:, 1], 0.1 * shift[:, 0] + 0.5 * shift[:, 1]]
    assert np.allclose(s.p.vel - vel0, expect_u, rtol=1e-9, atol=1e-15)


def test_without_correction_the_fields_stay_with_the_particle():
    n, dx = 20, 1.0 / 20
    s = make(lattice(n, dx, jitter=0.1), dx, regularisation="shift")
    s.p.rho[:] = 1.0 + 0.01 * s.p.pos[:, 0]
    shift, (_pos0, rho0, vel0) = _shift_of(s)
    assert np.abs(shift).max() > 1e-4 * dx
    assert np.array_equal(s.p.rho, rho0) and np.array_equal(s.p.vel, vel0)


def test_one_shift_at_a_time():
    with pytest.raises(ValueError, match="regularisation"):
        SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=0.1, cs=10.0, nu=0.01,
                       shifting="fickian", regularisation="shift")


def buffers_and_wall_scene():
    """Jittered fluid between an inflow and an outflow buffer and over a wall, each of half the fluid's particle
    density, in the periodic unit box: (n, dx, pos, kind)."""
    n, dx = 24, 1.0 / 24
    fluid = lattice(n, dx, jitter=0.15)
    fluid[:, 0] = fluid[:, 0] * 0.6 + 0.2
    fluid[:, 1] = fluid[:, 1] * 0.8 + 0.2
    ys = (np.arange(n) + 0.5) * dx
    inflow, in_kind = _sparse_layer(INFLOW, 0.2 - (np.arange(4) + 0.5) * dx, ys, dx)
    outflow, out_kind = _sparse_layer(OUTFLOW, 0.8 + (np.arange(4) + 0.5) * dx, ys, dx)
    wall, wall_kind = _sparse_layer(BOUNDARY, 0.2 + (np.arange(14) + 0.5) * dx, 0.2 - (np.arange(4) + 0.5) * dx, dx)
    pos = np.vstack([fluid, inflow, outflow, wall])
    kind = np.r_[np.full(len(fluid), FLUID), in_kind, out_kind, wall_kind]
    return n, dx, pos, kind


@pytest.mark.parametrize("taylor,wall_rule", [(False, "free"), (True, "no_inward")])
def test_the_numba_walk_equals_the_row_function(taylor, wall_rule):
    """The numba engine's block walk of the shift (sphstudy.solver.numba.shift_pass) and the row function the CUDA
    engine runs (sphstudy.solver.shifting.delta_plus_shift_row, here on the CPU) give the same shift, Taylor changes
    included, beside a wall and both buffers of half the fluid's particle density, across the periodic edges."""
    from sphstudy.solver.cells import CELL_REACH, build_cells, gather_sorted
    from sphstudy.solver.numba.shift_pass import delta_plus_shift
    from sphstudy.solver.shifting import R_CLUMP, SHIFT_WALL_RULES, delta_plus_shift_by_rows

    n, dx, pos, kind = buffers_and_wall_scene()
    solver = make(pos, dx, kind=kind, regularisation="shift")
    s, p = solver.settings, solver.p
    p.normal[: p.n][kind == BOUNDARY] = (0.0, 1.0)
    rng = np.random.default_rng(2)
    p.rho[: p.n] = 1.0 + 0.01 * rng.standard_normal(p.n)
    p.vel[: p.n] = rng.normal(0.0, 0.1, (p.n, 2))
    order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, solver._lo, solver._ncell, solver._cell_size)
    sorted_fields = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth, solver.codes[2],
                                  s.rho0, s.cs, s.p0)
    outs = []
    smoothing_rows = solver.sorted_h(order, cell_sorted)[:2]
    m = sorted_fields[0].shape[0]
    # the numba walk keeping the mean's weights as it goes (the bundle's shift_mean=removed), which must not change
    # the shift
    kept = (np.zeros((m, 256)), np.zeros((m, 256), dtype=np.int32), np.zeros(m, dtype=np.int64), np.zeros(p.n))
    for walk, smoothing, keep in ((delta_plus_shift, smoothing_rows, kept), (delta_plus_shift_by_rows, (), ())):
        out = (np.zeros((p.n, 2)), np.zeros(p.n), np.zeros((p.n, 2)))
        walk(*sorted_fields, cell_start, cell_sorted, solver._ncell, CELL_REACH, solver._periodic, solver._len,
             solver.codes[0], s.h, s.support, *smoothing, order, 0.05 * dx * dx, R_CLUMP, s.rho0, 0.1 * s.h, taylor,
             SHIFT_WALL_RULES.index(wall_rule), *out, *keep)
        outs.append(out)
    assert kept[2][sorted_fields[1] == FLUID].min() > 0
    assert np.abs(outs[1][0]).max() > 1e-4 * dx and (not taylor or np.abs(outs[1][1]).max() > 0)
    for fast, rows in zip(outs[0], outs[1], strict=True):
        assert np.abs(fast - rows).max() <= 1e-12 * max(np.abs(rows).max(), 1e-300)
