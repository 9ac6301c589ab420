"""numerics.shift_mean=removed: the delta+-SPH shift less its Shepard average (sphstudy.solver.shifting.
remove_shift_mean): against a NumPy reference, and what it keeps and drops of the plain shift."""
import numpy as np
import pytest
from _lattice import lattice
from test_shifting import _shift_of, make

from sphstudy.solver.kernels import SIGMA

QUINTIC = 3


def shepard_mean(pos, vol, h, vec):
    """sum_b V_b W(r_ab, h) v_b / sum_b V_b W(r_ab, h) over all pairs of the periodic unit box, in NumPy."""
    d = pos[:, None, :] - pos[None, :, :]
    d -= np.round(d)
    q = np.hypot(d[..., 0], d[..., 1]) / h
    # the quintic spline (Morris, Fox & Zhu 1997), written out: (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5, each term where > 0
    f = sum(c * np.clip(r - q, 0.0, None) ** 5 for c, r in ((1.0, 3.0), (-6.0, 2.0), (15.0, 1.0)))
    w = f * SIGMA[QUINTIC, 1] / h**2 * vol[None, :]
    return (w @ vec) / w.sum(axis=1)[:, None]


def test_the_removed_shift_is_the_plain_one_less_its_numpy_shepard_average():
    n, dx = 20, 1.0 / 20
    pos = lattice(n, dx, jitter=0.05, seed=3)
    plain, _ = _shift_of(make(pos, dx, regularisation="shift"))
    removed, _ = _shift_of(make(pos, dx, regularisation="shift", shift_mean="removed"))
    reference = plain - shepard_mean(pos, np.full(len(pos), dx * dx), 1.1 * dx, plain)
    assert np.abs(plain).max() > 1e-4 * dx  # a shift to speak of, below the cap
    assert np.abs(removed - reference).max() < 1e-12 * dx + 1e-9 * np.abs(plain).max()


def _long_wave(n, dx, amplitude):
    """A lattice compressed and stretched along one wave across the unit box (x + a sin(2 pi x)): a concentration
    gradient that is smooth on the kernel's scale, as a strained flow or a refinement edge makes."""
    pos = lattice(n, dx)
    pos[:, 0] = (pos[:, 0] + amplitude * np.sin(2 * np.pi * pos[:, 0])) % 1.0
    return pos


def test_a_smooth_concentration_gradient_drifts_the_plain_shift_and_not_the_removed_one():
    """On the long wave the plain shift moves every particle toward the stretched part, a drift of the fluid as a
    whole; less its mean, what is left of it is below 2 % of that."""
    n, dx = 30, 1.0 / 30
    pos = _long_wave(n, dx, 0.3 * dx)
    plain, _ = _shift_of(make(pos, dx, regularisation="shift"))
    removed, _ = _shift_of(make(pos, dx, regularisation="shift", shift_mean="removed"))
    # the drift's amplitude: the shift's projection on the wave (the concentration's gradient goes as sin 2 pi x)
    along = np.sin(2 * np.pi * pos[:, 0])
    drift_plain = np.dot(plain[:, 0], along) / np.dot(along, along)
    drift_removed = np.dot(removed[:, 0], along) / np.dot(along, along)
    assert abs(drift_plain) > 1e-3 * dx, drift_plain
    assert abs(drift_removed) < 0.02 * abs(drift_plain), (drift_plain, drift_removed)


@pytest.mark.parametrize("shift_mean", ["kept", "removed"])
def test_both_order_a_jittered_lattice(shift_mean):
    """Repeated shifts (no flow) move a jittered lattice back toward uniform spacing: the closest pair opens."""
    n, dx = 20, 1.0 / 20
    solver = make(lattice(n, dx, jitter=0.15), dx, regularisation="shift", shift_mean=shift_mean)
    p = solver.p

    def closest():
        solver.compute_rhs()
        return np.sqrt(solver.min_r2[: p.n].min()) / dx

    d0 = closest()
    for _ in range(60):
        solver.dt = 0.25 * solver.settings.h / solver.settings.cs
        solver.regularise()
    d1 = closest()
    assert d1 > d0 + 0.2 and d1 > 0.8, (d0, d1)


def test_taylor_with_the_mean_removed_is_refused():
    with pytest.raises(ValueError, match="shift_mean"):
        make(lattice(4, 0.25), 0.25, regularisation="shift", shift_mean="removed", shift_correction="taylor")


def test_without_the_shift_the_bundles_shift_mean_is_moot_and_keeps_the_run_hash():
    """scheme=modern regularisation=none runs no shift: the bundle's shift_mean=removed neither refuses it nor enters
    its hash, so those runs keep their folders."""
    from sphstudy.config import validate
    from sphstudy.schemes import BUNDLES
    from sphstudy.store import config_hash

    modern = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"}
    unshifted = {**modern, "regularisation": "none", "beta": 0.07, "re": 60.0}
    with_mean = validate({**unshifted, "numerics": dict(BUNDLES["modern"]["numerics"])})
    kept = dict(BUNDLES["modern"]["numerics"], shift_mean="kept")
    assert with_mean["numerics"]["shift_mean"] == "kept"
    assert config_hash(with_mean) == config_hash(validate({**unshifted, "numerics": kept}))
    shifted = validate({**modern, "re": 60.0, "numerics": dict(BUNDLES["modern"]["numerics"])})
    assert config_hash(shifted) != config_hash(validate({**modern, "re": 60.0, "numerics": kept}))


def kept_weights(solver):
    """The cell lists and sorted fields of ``solver``'s particles and the mean's weights its shift walk keeps (the
    width grown on the first walk): (fields, skind, grid, sh, sreach, order, kept)."""
    from sphstudy.solver.cells import build_cells, gather_sorted
    from sphstudy.solver.numba.shift_pass import KeptWeights, shift_walk
    from sphstudy.solver.shifting import R_CLUMP

    s, p = solver.settings, solver.p
    order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, solver._lo, solver._ncell, solver._cell_size)
    fields, skind, wall = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth,
                                        solver.codes[2], s.rho0, s.cs, s.p0)
    sh, sreach, reach = solver.sorted_h(order, cell_sorted)
    grid = (cell_start, cell_sorted, solver._ncell, reach, solver._periodic, solver._len, solver.codes[0], s.h)
    kept = KeptWeights()
    assert kept.w.shape[1] == 0  # the first walk overflows, grows the width and walks again
    shift_walk((fields, skind, wall, *grid, s.support, sh, sreach, order, 1e-3 * s.h, R_CLUMP, s.rho0, 0.1 * s.h,
                False, 0, np.zeros((p.n, 2)), np.zeros(p.n), np.zeros((p.n, 2))), kept, fields.shape[0], p.n)
    assert kept.w.shape[1] >= kept.m[: fields.shape[0]].max() > 0 and kept.m[: fields.shape[0]].min() >= 0
    return fields, skind, grid, sh, sreach, order, kept


def test_the_kept_weights_mean_equals_the_row_function():
    """The numba engine's mean from the weights its shift walk keeps (sphstudy.solver.numba.shift_pass.kept_mean) and
    the row function the CUDA engine runs (sphstudy.solver.shifting.shift_mean_row, here on the CPU) give the same
    average and the same buffer flags beside a wall and both buffers, across the periodic edges."""
    from test_shifting import FLUID, buffers_and_wall_scene

    from sphstudy.solver.numba.shift_pass import kept_mean
    from sphstudy.solver.shifting import shift_mean_by_rows

    n, dx, pos, kind = buffers_and_wall_scene()
    solver = make(pos, dx, kind=kind, regularisation="shift", shift_mean="removed")
    s, p = solver.settings, solver.p
    fields, skind, grid, _sh, _sreach, order, kept = kept_weights(solver)
    shift = np.random.default_rng(4).normal(0.0, 1e-3 * dx, (p.n, 2))
    mean = np.zeros((p.n, 2))
    m = fields.shape[0]
    kept_mean(fields, skind, solver.codes[0], order, shift[order], kept.w[:m], kept.b[:m], kept.m[:m], mean)
    rows = (np.zeros((p.n, 2)), np.zeros(p.n))
    shift_mean_by_rows(fields, skind, *grid, s.support, order, shift, *rows)
    fl = kind == FLUID
    assert np.abs(rows[0][fl]).max() > 1e-5 * dx and set(np.unique(rows[1][fl])) >= {0.0, 1.0, 2.0}
    assert np.abs(mean[fl] - rows[0][fl]).max() <= 1e-12 * np.abs(rows[0]).max()
    assert np.array_equal(kept.beside[: p.n][fl], rows[1][fl])


def test_with_h_per_particle_the_kept_mean_is_the_numpy_average_at_each_particles_own_h():
    """With a smoothing length per particle (the refinement's), the mean takes each particle's own kernel, W(r, h_a),
    over its FLUID neighbours: equal to a NumPy all-pairs average with the buffers and the wall weighted 0."""
    from test_shifting import FLUID, buffers_and_wall_scene

    from sphstudy.solver.numba.shift_pass import kept_mean

    n, dx, pos, kind = buffers_and_wall_scene()
    solver = make(pos, dx, kind=kind, regularisation="shift", shift_mean="removed")
    s, p = solver.settings, solver.p
    h = np.where(p.pos[: p.n, 0] > 0.5, 1.5 * s.h, s.h)
    p.h[: p.n] = h
    solver.smoothing_changed()
    assert solver.variable_h
    fields, skind, _grid, _sh, _sreach, order, kept = kept_weights(solver)
    shift = np.random.default_rng(5).normal(0.0, 1e-3 * dx, (p.n, 2))
    mean = np.zeros((p.n, 2))
    m = fields.shape[0]
    kept_mean(fields, skind, solver.codes[0], order, shift[order], kept.w[:m], kept.b[:m], kept.m[:m], mean)
    d = pos[:, None, :] - pos[None, :, :]
    d -= np.round(d)
    q = np.hypot(d[..., 0], d[..., 1]) / h[:, None]
    f = sum(c * np.clip(r - q, 0.0, None) ** 5 for c, r in ((1.0, 3.0), (-6.0, 2.0), (15.0, 1.0)))
    fl = kind == FLUID
    w = f[fl] * (fl * dx * dx)[None, :]
    reference = (w @ shift) / w.sum(axis=1)[:, None]
    assert np.abs(reference - shift[fl]).max() > 1e-4 * dx  # the average is not the shift itself
    assert np.abs(mean[fl] - reference).max() <= 1e-12 * np.abs(reference).max()


def test_beside_a_wall_the_shift_keeps_its_mean():
    """Fluid above a full wall with one particle half a spacing too close to it: the fluid with the wall in its
    support keeps the plain shift (its mean too: the wall's concentration gradient is what holds the fluid off the
    wall, and less its mean the fluid drew away from the walls), the fluid further up is shifted less its mean."""
    from test_shifting import BOUNDARY, FLUID, _fluid_over_a_wall, _over_wall_solver, _within_support

    n, dx = 20, 1.0 / 20
    pos, kind = _fluid_over_a_wall(dx, n, sparse=False)
    pos[kind == FLUID] = lattice(n, dx, jitter=0.05)[kind[: n * n] == FLUID] * [1.0, 0.8] + [0.0, 0.2]
    low = np.flatnonzero(kind == FLUID)[np.argmin(pos[kind == FLUID, 1])]
    pos[low, 1] -= 0.5 * dx
    plain, _ = _shift_of(_over_wall_solver(pos, kind, dx, regularisation="shift"))
    removed, _ = _shift_of(_over_wall_solver(pos, kind, dx, regularisation="shift", shift_mean="removed"))
    near = (kind == FLUID) & _within_support(pos, kind == BOUNDARY, 3.3 * dx)
    far = (kind == FLUID) & ~near
    assert removed[low, 1] > 0.1 * np.abs(removed).max()  # still pushed off the wall
    assert np.array_equal(removed[near], plain[near])
    assert np.abs(removed[far] - plain[far]).max() > 1e-3 * np.abs(plain[far]).max()
