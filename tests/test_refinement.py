"""Adaptive particle resolution (sphstudy.solver.refinement): pair sums with a smoothing length per particle against
the NumPy reference, momentum conservation across levels, split and merge conserving mass and momentum, and the
Taylor-Green vortex decaying at its analytic rate across a refinement interface."""
from __future__ import annotations

import numpy as np
import pytest
from test_rhs_reference import DX, assert_close, channel_scene, periodic_scene, settings_for
from test_taylor_green import RATE, T_HALF, U, check

from sphstudy.registry import DEAD, FLUID, KERNELS
from sphstudy.solver.numba.core import Particles, Solver
from sphstudy.solver.reference import reference_rhs
from sphstudy.solver.refinement import Regions, level_counts, merge_candidates, merge_groups, split_rows, stray_groups

#: h of the particles right of the middle, in the run's h: a quintic pair reaches 3 h_ab, which the periodic
#: 16-cell box holds at 1.5; the other kernels reach 2 h_ab
RATIO = {"quintic": 1.5, "wendland": 2.0, "cubic": 2.0, "quadratic": 2.0}


def mixed_h(fields, s, ratio):
    """h per particle: the run's h left of the middle, ``ratio`` times it right of it (the body's particles keep h)."""
    h = np.full(len(fields["pos"]), s.h)
    h[fields["pos"][:, 0] > 8 * DX] *= ratio
    return h


def solver_rhs(fields, box, s, h):
    p = Particles(**{k: v.copy() for k, v in fields.items()}, h=h.copy())
    solver = Solver(s, box, p)
    assert solver.variable_h
    solver.compute_rhs()
    return solver.acc_p[: p.n].copy(), solver.acc_v[: p.n].copy(), solver.drho[: p.n].copy()


@pytest.mark.parametrize("kernel", KERNELS.names)
@pytest.mark.parametrize("viscosity", ["morris", "takeda"])
def test_pair_sums_with_a_smoothing_length_per_particle_match_the_reference(kernel, viscosity):
    """Walls, buffers, a rotating disk and dead rows, with two smoothing lengths: the kernel at h_ab everywhere."""
    fields, box = channel_scene()
    s = settings_for(kernel, viscosity, "background")
    h = mixed_h(fields, s, RATIO[kernel])
    got = solver_rhs(fields, box, s, h)
    want = reference_rhs(**fields, settings=s, box=box, h=h)
    for g, w, label in zip(got, want, ("acc_p", "acc_v", "drho"), strict=True):
        assert_close(g, w, f"{kernel}/{viscosity} {label}")
    # the mixed smoothing lengths change the sums: the test would see a solver that ignored them
    uniform = reference_rhs(**fields, settings=s, box=box)
    assert np.abs(uniform[0] - want[0]).max() > 1e-3 * np.abs(want[0]).max()


@pytest.mark.parametrize("kernel", ["cubic", "wendland"])  # the 12-cell periodic height holds 2 h_ab
def test_pair_forces_conserve_momentum_across_levels(kernel):
    """Fluid alone in a doubly periodic box with two smoothing lengths: sum_a m_a a_a = 0 (h_ab is symmetric)."""
    fields, box = periodic_scene()
    fluid = fields["kind"] == FLUID
    fields = {k: v[fluid].copy() for k, v in fields.items()}
    s = settings_for(kernel, "morris", "background")
    h = mixed_h(fields, s, RATIO[kernel])
    acc_p, acc_v, _ = solver_rhs(fields, box, s, h)
    m = fields["mass"][:, None]
    for acc, label in ((acc_p, "pressure"), (acc_v, "viscous")):
        total = np.abs((m * acc).sum(axis=0)).max()
        scale = (m * np.abs(acc)).sum()
        assert total <= 1e-13 * scale, f"{label}: net force {total:.3e} of {scale:.3e}"


def test_the_summation_density_with_a_smoothing_length_per_particle_matches_the_reference():
    """rho_a = sum_b m_b W(r_ab, h_ab) over every live kind, walls and buffers included, against all pairs in NumPy
    (the channel scene's, two smoothing lengths, the periodic axis folded); the rows not asked keep their density."""
    from sphstudy.solver.cells import build_cells, gather_sorted
    from sphstudy.solver.kernels import SIGMA, shape
    from sphstudy.solver.mixed_density import mixed_summation_density

    fields, box = channel_scene()
    s = settings_for("quintic", "morris", "background")
    h = mixed_h(fields, s, RATIO["quintic"])
    solver = Solver(s, box, Particles(**{k: v.copy() for k, v in fields.items()}, h=h.copy()))
    p = solver.p
    order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, solver._lo, solver._ncell, solver._cell_size)
    sorted_fields, skind, _ = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth,
                                            solver.codes[2], s.rho0, s.cs, s.p0)
    sh, sreach, _ = solver.sorted_h(order, cell_sorted)
    target = (p.kind[: p.n] == FLUID) & (np.arange(p.n) % 2 == 0)
    rho = np.full(p.n, -1.0)
    mixed_summation_density(sorted_fields, skind, cell_start, cell_sorted, solver._ncell, sreach, solver._periodic,
                            solver._len, solver.codes[0], sh, s.support / s.h, target[order], order, rho)
    live = np.flatnonzero(p.kind[: p.n] != DEAD)
    code = KERNELS.code("quintic")
    for a in np.flatnonzero(target):
        d = p.pos[a] - p.pos[live]
        for axis in range(2):
            if box.periodic[axis]:
                d[:, axis] -= box.length[axis] * np.rint(d[:, axis] / box.length[axis])
        hab = 0.5 * (h[a] + h[live])
        q = np.hypot(d[:, 0], d[:, 1]) / hab
        w = np.array([shape(code, qq)[0] for qq in q]) * SIGMA[code, 1] / hab**2
        assert rho[a] == pytest.approx(float((p.mass[live] * w).sum()), rel=1e-12)
    assert np.all(rho[~target] == -1.0)


def test_the_settled_coarse_particles_of_the_refined_base_case_start_at_rest_density():
    """At the start of the refined base case (the coarse lattice unmoved) the settled coarse particles' summation
    density over the lattice's kernel sum is rho0 to round-off; none of them is level 0 or within a blend of level
    0's shapes, and the others keep their density."""
    from sphstudy.run import cylinder_run

    run = cylinder_run(refined_case(refinement={"levels": 2}))
    solver = run.backend.solver
    p, regions = solver.p, solver.regions
    fluid = np.flatnonzero(p.kind[: p.n] == FLUID)
    levels = regions.levels_of(p.mass[fluid])
    settled = regions.settled_coarse(p.pos[fluid], levels, p.h[fluid], solver.settings.h)
    assert settled.sum() > 0.3 * fluid.size and np.all(levels[settled] >= 1)
    assert np.all(regions.depth(p.pos[fluid][settled], 0) < -regions.blend)
    before = p.rho[: p.n].copy()
    solver.settle_coarse_density()
    changed = p.rho[fluid][settled] / solver.settings.rho0 - 1.0
    assert np.abs(changed).max() < 1e-9  # the merged lattice sites carry round-off of their centres of mass
    assert np.all(p.rho[fluid][~settled] == before[fluid][~settled])


def random_fluid(n=200, seed=3):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 1.0, (n, 2))
    p = Particles(pos=pos, vel=rng.normal(0.0, 1.0, (n, 2)), rho=1.0 + 0.01 * rng.standard_normal(n),
                  mass=np.full(n, 0.01 ** 2) * rng.uniform(0.9, 1.1, n), kind=np.full(n, FLUID), h=np.full(n, 0.022))
    p.ensure_capacity(4 * n)
    return p


def totals(p):
    live = p.kind[: p.n] != DEAD
    m = p.mass[: p.n][live]
    return m.sum(), (m[:, None] * p.vel[: p.n][live]).sum(axis=0), (m[:, None] * p.pos[: p.n][live]).sum(axis=0)


def test_split_conserves_mass_momentum_and_centre_of_mass_exactly():
    p = random_fluid()
    box = (np.zeros(2), np.ones(2) * 10.0, np.array([False, False]))  # wide enough that nothing wraps
    before = totals(p)
    acc = np.zeros((p.pos.shape[0], 2))
    acc[: p.n] = 1.0 + np.arange(p.n)[:, None]
    split_rows(p, np.arange(0, 200, 3), {"acc": acc}, *box)
    after = totals(p)
    assert p.n == 200 + 3 * 67
    assert after[0] == pytest.approx(before[0], rel=1e-15, abs=0)
    np.testing.assert_allclose(after[1], before[1], rtol=1e-14, atol=0)
    np.testing.assert_allclose(after[2], before[2], rtol=1e-14, atol=0)
    assert np.all(acc[200:p.n, 0] == acc[np.repeat(np.arange(0, 200, 3), 3), 0])  # daughters carry the parent's rates
    assert np.count_nonzero(p.mass[: p.n] < 0.3 * 0.01 ** 2) == 4 * 67  # a quarter of the parent's mass each


def test_merge_conserves_mass_and_momentum_and_undoes_a_split():
    p = random_fluid()
    box = (np.zeros(2), np.ones(2), np.array([True, True]))
    ref = {name: getattr(p, name)[: p.n].copy() for name in ("pos", "vel", "rho", "mass", "h")}
    before = totals(p)
    rows = np.arange(p.n)
    split_rows(p, rows, {}, *box)
    # the four daughters of each parent: its own row and three appended in order
    groups = np.c_[rows, 200 + 3 * rows, 201 + 3 * rows, 202 + 3 * rows]
    merge_groups(p, groups, {}, *box)
    after = totals(p)
    assert after[0] == pytest.approx(before[0], rel=1e-14, abs=0)
    np.testing.assert_allclose(after[1], before[1], rtol=1e-13, atol=1e-15)
    for name, want in ref.items():
        np.testing.assert_allclose(getattr(p, name)[:200], want, rtol=1e-12, atol=1e-14, err_msg=name)
    assert np.all(p.kind[200:p.n] == DEAD)


def test_merge_takes_four_of_one_level_in_one_coarse_cell():
    """The merge's groups: four of a level in one cell 2 dx_k wide; a cell of five merges four, one of three none."""
    dx0 = 0.1
    pos = np.array([[0.01, 0.01], [0.05, 0.05], [0.15, 0.02], [0.12, 0.18], [0.19, 0.19],  # five in cell (0, 0)
                    [0.31, 0.01], [0.35, 0.05], [0.38, 0.15]])  # three in cell (1, 0)
    n = len(pos)
    p = Particles(pos=pos, vel=np.zeros((n, 2)), rho=np.ones(n), mass=np.full(n, 0.01), kind=np.full(n, FLUID),
                  h=np.full(n, 0.11))
    groups = merge_candidates(p, np.arange(n), np.zeros(n, dtype=np.int64), dx0, np.zeros(2))
    assert groups.shape == (1, 4) and set(groups[0]) <= {0, 1, 2, 3, 4}


def test_strays_deep_in_a_coarse_region_merge_with_their_nearest_of_a_level():
    """Fine particles that left level 0's box one by one: four spread over four coarse cells 0.5 D beyond the
    edge merge (the lattice cells would not take them), an isolated one beside them waits, and four in the
    first coarser spacing beyond the edge are left to the lattice cells."""
    dx0 = 0.05  # coarse cells 0.1 wide; level 0's box ends at x = 0.5
    regions = Regions(levels=2, dx0=dx0, boxes=(((-1.0, -1.0, 0.5, 2.0),),))
    deep = [[0.99, 0.49], [1.01, 0.49], [0.99, 0.51], [1.02, 0.52]]  # around a corner shared by four cells
    lone = [[1.4, 0.5]]
    near_edge = [[0.56, 0.2], [0.57, 0.2], [0.56, 0.21], [0.57, 0.21]]  # 0.06-0.07 beyond: one coarse spacing
    pos = np.array(deep + lone + near_edge)
    n = len(pos)
    p = Particles(pos=pos, vel=np.zeros((n, 2)), rho=np.ones(n), mass=np.full(n, dx0 * dx0), kind=np.full(n, FLUID),
                  h=np.full(n, 0.11))
    levels = np.zeros(n, dtype=np.int64)
    rows = np.arange(n)
    assert merge_candidates(p, rows[:5], levels, dx0, np.zeros(2)).shape == (0, 4)
    groups = stray_groups(p, rows, levels, regions, np.zeros(n, dtype=bool), np.array([2.0, 1.0]),
                          np.array([False, True]))
    assert groups.shape == (1, 4) and set(groups[0]) == {0, 1, 2, 3}


def refined_taylor_green(n: int, **settings) -> Solver:
    """The vortex of tests/test_taylor_green.py on an n x n lattice, coarsened to level 1 (2 dx, 2 h) outside the
    band 0.25 <= y < 0.75 by the merge itself; the band's edges cut through the vortices, so particles cross them."""
    from test_taylor_green import taylor_green

    solver = taylor_green(n, **settings)
    dx = 1.0 / n
    solver.regions = Regions(levels=2, dx0=dx, boxes=(((-1.0, 0.25, 2.0, 0.75),),), blend=2 * solver.settings.support)
    solver.refine()
    return solver


MODERN = {"integrator": "kdk", "c_visc": 0.125, "density": "delta", "delta_form": "antuono", "regularisation": "shift",
          "p0": 0.0}


def test_refined_taylor_green_starts_on_two_lattices():
    solver = refined_taylor_green(40, **MODERN)
    counts = level_counts(solver.p, solver.regions)
    assert counts.tolist() == [800, 200]  # the band's half of 40 x 40 fine, the rest in fours
    assert solver.variable_h and solver.h_max == pytest.approx(2 * solver.settings.h)
    p, h = solver.p, solver.p.h[: solver.p.n]
    middle = np.abs(p.pos[: p.n, 1] - 0.5) < 0.25 - 2 * solver.settings.support  # deeper than the blend
    assert np.all(h[middle] == solver.settings.h) and h.max() == pytest.approx(2 * solver.settings.h)


def test_taylor_green_across_a_refinement_interface_decays_at_the_analytic_rate():
    """Issue target: within 2 % of the analytic decay rate up to half amplitude, particles splitting and merging
    across both edges of the band all along."""
    solver = refined_taylor_green(50, **MODERN)
    p = solver.p
    mass0 = p.mass[: p.n][p.kind[: p.n] != DEAD].sum()

    def kinetic_energy():
        live = p.kind[: p.n] != DEAD
        return 0.5 * float((p.mass[: p.n][live] * (p.vel[: p.n][live] ** 2).sum(axis=1)).sum())

    ke0 = kinetic_energy()
    assert ke0 == pytest.approx(0.25 * U * U, rel=0.02)
    rates = {}
    for t in np.linspace(T_HALF / 4, T_HALF, 6):
        while solver.time < t:
            solver.step()
        rates[round(solver.time, 4)] = -np.log(kinetic_energy() / ke0) / solver.time / RATE
    splits, merges = solver.refined
    assert splits > 100 and merges > 100, solver.refined
    assert p.mass[: p.n][p.kind[: p.n] != DEAD].sum() == pytest.approx(mass0, rel=1e-12)
    check(rates, tol=0.02)


# -- the refined base case: regions, the coarsened lattice, the run file ------------------------------------------
def refined_case(**over):
    from sphstudy.config import derive
    from sphstudy.schemes import BUNDLES

    modern = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"} | {
        "numerics": dict(BUNDLES["modern"]["numerics"])}
    return derive({**modern, "re": 60.0, "resolution": 16, **over})


def test_one_level_keeps_every_run_hash():
    """refinement.levels=1 is the uniform lattice: its regions' sizes do not enter the hash, so no run is new."""
    from sphstudy.config import validate
    from sphstudy.store import config_hash

    plain = validate({"re": 60.0})
    assert config_hash(plain) == config_hash(validate({"re": 60.0, "refinement": {"radius": 3.0}}))
    assert config_hash(plain) == config_hash({k: v for k, v in plain.items() if k != "refinement"})
    refined = validate({"re": 60.0, "resolution": 12, "refinement": {"levels": 2, "radius": 1.5}, "integrator": "kdk",
                        "density": "delta"})
    assert config_hash(plain) != config_hash(refined)


def test_the_refined_base_case_starts_on_nested_lattices():
    """Two levels at D/dx 16: the body's circle and the wake box at dx, the rest and both buffers at 2 dx (reaching
    4 dx beyond the domain's ends); the fluid's mass that of the uniform lattice, the coarse sites on their lattice."""
    from sphstudy.regions import case_regions
    from sphstudy.registry import BOUNDARY, INFLOW, OUTFLOW
    from sphstudy.scene import cylinder_scene

    uniform = cylinder_scene(refined_case()).particles
    case = refined_case(refinement={"levels": 2})
    scene = cylinder_scene(case)
    p = scene.particles
    flow = p.kind[: p.n] != BOUNDARY
    fluid_mass = p.mass[: p.n][p.kind[: p.n] == FLUID].sum()
    assert fluid_mass == pytest.approx(uniform.mass[: uniform.n][uniform.kind[: uniform.n] == FLUID].sum(), rel=1e-12)
    assert (scene.x_in, scene.x_out) == (4 * case.dx, case.length - 4 * case.dx)  # the uniform run's thresholds
    assert scene.box.lo[0] == pytest.approx(-4 * case.dx) and p.pos[: p.n, 0].min() > scene.box.lo[0]
    levels = case_regions(case).levels_of(p.mass[: p.n])
    assert set(np.unique(levels[flow])) == {0, 1}
    buffers = np.isin(p.kind[: p.n], (INFLOW, OUTFLOW))
    assert np.all(levels[buffers] == 1) and scene.buffer_width == pytest.approx(8 * case.dx)
    coarse = flow & (levels == 1)
    sites = p.pos[: p.n][coarse] / (2 * case.dx) - 0.5
    assert np.abs(sites - np.rint(sites)).max() < 1e-9
    regions = case_regions(case)
    fine_sites = p.pos[: p.n][flow & (levels == 0)]
    assert regions.depth(fine_sites, 0).min() > -2 * np.sqrt(2) * case.dx  # within a coarse cell of the shapes
    h = p.h[: p.n]
    assert np.all(h[flow & (levels == 1)] == 2 * case.h) and h[flow & (levels == 0)].min() == case.h
    counts = level_counts(p, case_regions(case))
    assert counts[1] > 0 and counts.sum() * 1.0 < 0.5 * uniform.n


def test_a_refined_run_records_its_levels(tmp_path):
    from sphstudy.run import run_case

    case = refined_case(refinement={"levels": 2}, t_end=0.3, steady={"enabled": False})
    result = run_case(case)
    assert result.status == "ok"
    n0, n1 = np.asarray(result.series["n_level0"]), np.asarray(result.series["n_level1"])
    assert n0.min() > 0 and n1.min() > 0 and "n_splits" in result.series
    assert np.all(np.isfinite(result.series["cd"]))


def test_a_refined_run_resumes_bit_for_bit_from_a_checkpoint(tmp_path):
    """The smoothing lengths, the levels (the masses) and the split and merge counts travel in the checkpoint: a
    refined run stopped at t* 0.3 and resumed ends where the uninterrupted run ends, bit for bit."""
    from test_scheme import whole_and_resumed

    case = refined_case(refinement={"levels": 2}, t_end=0.6, steady={"enabled": False})
    whole, resumed = whole_and_resumed(case, 0.3, tmp_path / "checkpoint.npz")
    assert resumed.steps == whole.steps and whole.series["n_splits"][-1] > 0
    for key in ("cd", "cl", "n_level0", "n_level1", "n_splits", "n_merges"):
        np.testing.assert_array_equal(resumed.series[key], whole.series[key], err_msg=key)


def refined_channel(levels: int, **channel):
    from test_channel import MODERN

    from sphstudy.config import derive

    return derive(MODERN | {"scene": "channel", "resolution": 20, "re": 20.0, "alpha": 1.3, "eos": "linear",
                            "channel": channel, "refinement": {"levels": levels}})


def test_the_refined_channel_meets_its_walls_with_far_field_particles_only():
    """Two levels at D/dx 20 in the benchmark's channel: the walls are laid at the far field's spacing and h, as deep
    as its kernel support; every fluid particle within a coarse support of a wall is of the far level on its own h;
    the fluid's mass is the uniform lattice's, and the refined run keeps the uniform run's thresholds."""
    from sphstudy.channel import channel_layout
    from sphstudy.regions import case_regions
    from sphstudy.registry import BOUNDARY

    uniform = channel_layout(refined_channel(1)).particles
    case = refined_channel(2)
    scene = channel_layout(case)
    p, n = scene.particles, scene.particles.n
    kind, pos, h = p.kind[:n], p.pos[:n], p.h[:n]
    walls = (kind == BOUNDARY) & ~p.body[:n]
    far_dx, far_h = 2 * case.dx, 2 * case.h
    far_support = case.support * 2
    assert np.allclose(p.mass[:n][walls], case.rho0 * far_dx**2) and np.allclose(h[walls], far_h)
    assert p.depth[:n][walls].max() + 0.5 * far_dx >= far_support
    gaps = np.diff(np.unique(np.round(pos[walls, 0], 9)))
    assert np.allclose(gaps, far_dx)
    flow = kind != BOUNDARY
    levels = case_regions(case).levels_of(p.mass[:n])
    near_wall = flow & ((pos[:, 1] < far_support) | (pos[:, 1] > case.width - far_support))
    assert near_wall.sum() > 0 and np.all(levels[near_wall] == 1) and np.allclose(h[near_wall], far_h)
    assert set(np.unique(levels[flow])) == {0, 1}
    fluid = kind == FLUID
    assert p.mass[:n][fluid].sum() == pytest.approx(uniform.mass[: uniform.n][uniform.kind[: uniform.n] == FLUID].sum(),
                                                    rel=1e-12)
    assert (scene.x_in, scene.x_out) == (case.buffer_layers * case.dx, case.length - case.buffer_layers * case.dx)
    body = p.body[:n]
    assert np.allclose(h[body], 0.0) or np.allclose(h[body], case.h)  # the body keeps the run's (finest) h


def test_the_packed_start_of_a_refined_channel_moves_level_0_as_the_uniform_packing_does():
    """numerics.fluid_start=relaxed with two levels at D/dx 20: the packing reaches one kernel support inside level
    0's circle (0.555 D beyond the surface, not relax_radius's 1 D), every particle it moves and every neighbour of
    one is of level 0, and the moved particles end where the uniform lattice's packing of the same reach puts them."""
    from sphstudy.channel import channel_layout
    from sphstudy.regions import case_regions
    from sphstudy.scene import relaxed_start

    def packed(levels, relax_radius):
        from test_channel import MODERN

        from sphstudy.config import derive

        numerics = MODERN.get("numerics", {}) | {"fluid_start": "relaxed", "relax_sweeps": 300,
                                                 "relax_radius": relax_radius}
        case = derive(MODERN | {"scene": "channel", "resolution": 20, "re": 20.0, "alpha": 1.3, "eos": "linear",
                                "refinement": {"levels": levels}, "numerics": numerics})
        layout = channel_layout(case)
        p = layout.particles
        before = p.pos[: p.n].copy()
        info = relaxed_start(case, layout)
        return case, layout, before, info

    case, refined, before, info = packed(2, 1.0)
    reach = case.config["refinement"]["radius"] - case.support / case.diameter
    assert info["relax_reach"] == pytest.approx(reach - 0.5, rel=1e-12) and info["relax_sweeps"] > 1
    p = refined.particles
    moved = np.hypot(*(p.pos[: p.n] - before).T) > 0
    near = np.hypot(before[:, 0] - case.center[0], before[:, 1] - case.center[1]) < reach * case.diameter + case.support
    levels = case_regions(case).levels_of(p.mass[: p.n])
    assert moved.sum() > 500 and np.all(levels[near & (p.kind[: p.n] == FLUID)] == 0)
    _, uniform, before_u, _ = packed(1, reach - 0.5)
    q = uniform.particles
    key = {tuple(np.round(x / case.dx, 6)): k for k, x in enumerate(before_u)}
    match = np.array([key[tuple(np.round(x / case.dx, 6))] for x in before[moved]])
    np.testing.assert_allclose(p.pos[: p.n][moved], q.pos[match], rtol=0, atol=1e-9 * case.dx)
    assert np.count_nonzero(np.hypot(*(q.pos[: q.n] - before_u).T) > 0) == moved.sum()


@pytest.mark.parametrize("change,parameter", [
    ({"resolution": 30}, "resolution"),  # 4.1 D x 30 = 123 rows: two levels cannot tile them
    ({"refinement": {"levels": 2, "wake_width": 3.8}}, "refinement.wake_width"),  # reaches the walls
    ({"refinement": {"levels": 2, "radius": 1.9}}, "refinement.radius"),  # reaches the inflow's threshold
])
def test_a_refined_channel_that_its_walls_or_lattice_cannot_hold_is_refused(change, parameter):
    from sphstudy.config import ConfigError, validate

    config = refined_channel(2).config | change
    with pytest.raises(ConfigError) as err:
        validate(config)
    assert err.value.parameter == parameter


def test_a_resolution_the_coarsest_spacing_cannot_tile_is_refused_with_the_nearest_that_can():
    """The channel's 4.1 D holds 246 sites at D/dx 60, not a multiple of 4: three levels are refused, and the
    refusal names D/dx 40 and 80, where 4.1 D and 22 D are whole numbers of coarse spacings.  D/dx 44 (180.4 sites,
    a multiple of 4 once rounded) is refused too: its lattice would leave 0.4 dx of the height unfilled.  The
    stream's 5 D side at D/dx 30 (150 sites) names 28 and 32."""
    from sphstudy.config import ConfigError, validate

    config = refined_channel(2).config | {"resolution": 60, "refinement": {"levels": 3}}
    with pytest.raises(ConfigError, match="tile 3 levels exactly: 40 and 80") as err:
        validate(config)
    assert err.value.parameter == "resolution"
    stream = {k: v for k, v in config.items() if k not in ("scene", "channel", "probes")} | {
        "side": 5.0, "resolution": 30}
    with pytest.raises(ConfigError, match="tile 3 levels exactly: 28 and 32"):
        validate(stream)
    with pytest.raises(ConfigError, match="180.4 sites"):
        validate(config | {"resolution": 44})


def test_the_refined_channels_checks_take_the_body_where_it_is():
    """Each check binds alone: in a channel twice as tall a circle reaching the inflow's threshold is refused by x
    alone; with the body 2.5 D above the bottom wall the top wall (1.6 D away) binds: a circle of 1.25 D plus a
    coarse support (0.39 D) is refused, one of 1.20 D accepted."""
    from sphstudy.config import ConfigError, validate

    base = refined_channel(2).config
    tall = base | {"channel": base["channel"] | {"height": 8.2, "y": 4.1}, "refinement": {"levels": 2, "radius": 1.9}}
    with pytest.raises(ConfigError, match="buffers' thresholds") as err:
        validate(tall)
    assert err.value.parameter == "refinement.radius"
    high = base | {"channel": base["channel"] | {"y": 2.5}}
    with pytest.raises(ConfigError, match="walls") as err:
        validate(high | {"refinement": {"levels": 2, "radius": 1.25}})
    assert err.value.parameter == "refinement.radius"
    assert validate(high | {"refinement": {"levels": 2, "radius": 1.20}})["refinement"]["radius"] == 1.20


@pytest.mark.slow
def test_plane_poiseuille_flow_holds_across_the_refined_channels_levels():
    """The modern bundle's channel without a body, H = 4.4 D at D/dx 10 (44 across the circle of level 0, 22 across
    the far field at the walls), two levels around (2.2 D, 2.2 D), Re 20, started on the profile: the velocity
    averaged over t* 3-6 in each quarter of the 8 D channel within 1 % (of the maximum) of 6 U y (H - y) / H^2 and
    the fluid's mass within 0.5 %.  Measured: 0.25-0.46 % per quarter (one lattice: 0.06-0.28 %), the mass -0.11 %."""
    from test_channel import MODERN, poiseuille_profile_errors

    from sphstudy.config import derive
    from sphstudy.run import cylinder_run

    height, length = 4.4, 8.0
    case = derive(MODERN | {"scene": "channel", "resolution": 10, "re": 20.0, "start": "impulsive",
                            "channel": {"length": length, "height": height, "cylinder": False, "x": 2.2, "y": 2.2},
                            "refinement": {"levels": 2, "radius": 1.5}})
    run = cylinder_run(case)
    p = run.scene.particles
    mass0 = p.mass[: p.n][p.kind[: p.n] == FLUID].sum()
    error = poiseuille_profile_errors(run, case, length, height, 3.0, 6.0)
    assert error.max() < 0.01, error
    assert set(np.unique(np.asarray(run.series["n_level0"]) > 0)) == {True}
    p = run.scene.particles
    assert abs(p.mass[: p.n][p.kind[: p.n] == FLUID].sum() / mass0 - 1) < 0.005
