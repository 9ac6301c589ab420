"""Each pair once (sphstudy.solver.numba.pairs_once) against the gather walk it replaces on one smoothing length:
the same sums to round-off on every particle kind, wall and viscosity, momentum conserved by the pair, the
stripes covering the grid, and the results independent of the number of threads."""
from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_rhs_reference import channel_scene, settings_for

from sphstudy.solver.cells import build_cells
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings
from sphstudy.solver.numba.pairs_once import R2MIN, stripe_rows


def passes(fields, box, settings, density=False):
    """The full pass's acc_p, acc_v, drho, min_r2; with ``density`` then the density pass's drho and gradients,
    twice (the second reads the gradients the first wrote)."""
    p = Particles(**{k: v.copy() for k, v in fields.items()})
    solver = Solver(settings, box, p)
    solver.compute_rhs()
    out = [solver.acc_p[: p.n].copy(), solver.acc_v[: p.n].copy(), solver.drho[: p.n].copy(),
           solver.min_r2[: p.n].copy()]
    if density:
        solver.grad_rho[: p.n] = np.random.default_rng(1).normal(0.0, 0.1, (p.n, 2))
        for _ in range(2):
            solver.continuity()
            out += [solver.drho[: p.n].copy(), solver.grad_rho[: p.n].copy()]
    if settings.pairs_once:
        scratch = solver.once_scratch
        assert scratch is not None, "the pass did not take the once walk"
        assert np.all(scratch[:, :R2MIN] == 0.0) and np.all(scratch[:, R2MIN] == np.inf), "scratch left dirty"
    return out


def assert_same_sums(gather, once, label):
    for i, (want, got) in enumerate(zip(gather, once, strict=True)):
        finite = np.isfinite(want)
        assert np.array_equal(finite, np.isfinite(got)), f"{label}, output {i}: infinities differ"
        scale = max(np.abs(want[finite]).max(), 1e-300)
        err = np.abs(got[finite] - want[finite]).max() / scale
        assert err < 1e-12, f"{label}, output {i}: relative difference {err:.2e}"


@pytest.mark.parametrize("extra", [{}, {"wall": "adami"},
                                   {"density": "delta", "integrator": "kdk"},
                                   {"density": "delta", "integrator": "kdk", "delta_form": "antuono", "wall": "adami"}],
                         ids=["paper", "adami", "delta_kdk", "antuono_adami"])
@pytest.mark.parametrize("viscosity", ["morris", "shao_lo", "takeda", "incompressible"])
def test_each_pair_once_gives_the_gathers_sums(extra, viscosity):
    """Walls, a rotating disk, inflow, outflow and dead rows (the reference scene of test_rhs_reference): the full
    pass and the density pass (delta-SPH, Antuono's gradients) agree with the gather to 1e-12."""
    fields, box = channel_scene()
    settings = dataclasses.replace(settings_for("quintic", viscosity, "linear"), **extra)
    density = "integrator" in extra
    gather = passes(fields, box, dataclasses.replace(settings, pairs_once=False), density)
    assert_same_sums(gather, passes(fields, box, settings, density), f"{viscosity} {extra}")


ANTUONO_ADAMI = {"density": "delta", "integrator": "kdk", "delta_form": "antuono", "wall": "adami"}


def mixed_h_scene(ny: int = 12, periodic_y: bool = False):
    """The reference scene (``ny`` fluid rows; with ``periodic_y`` no walls, y periodic) with h growing 1.5 times from
    left to right and across the rows, so that each pair's h_ab = (h_a + h_b) / 2 differs from either's."""
    fields, box = channel_scene(ny=ny, periodic_y=periodic_y)
    h = settings_for("quintic", "morris", "linear").h
    x, y = fields["pos"][:, 0] / box.length[0], (fields["pos"][:, 1] - box.lo[1]) / box.length[1]
    return {**fields, "h": h * (1.0 + 0.25 * x + 0.25 * np.abs(np.sin(np.pi * y)))}, box


def stripe_count(fields, box, settings) -> int:
    """The number of stripes the once walk cuts the scene's cell rows into."""
    solver = Solver(settings, box, Particles(**{k: v.copy() for k, v in fields.items()}))
    p = solver.p
    order, _start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, solver._lo, solver._ncell, solver._cell_size)
    return stripe_rows(solver._ncell[1], solver.sorted_h(order, cell_sorted)[2], box.periodic[1])[0]


@pytest.mark.parametrize("extra", [{}, ANTUONO_ADAMI], ids=["paper", "antuono_adami"])
@pytest.mark.parametrize("ny,periodic_y", [(12, False), (60, False), (60, True)])
def test_each_pair_once_with_a_smoothing_length_per_particle(extra, ny, periodic_y):
    """The reference scene with a smoothing length per particle (each pair at h_ab, the delta-SPH term at the
    particle's own h), on one stripe and on four or more (walls, the disk and both buffers in every phase's stripes,
    across a periodic lower edge): the once walk's sums are the gather's."""
    fields, box = mixed_h_scene(ny, periodic_y)
    settings = dataclasses.replace(settings_for("quintic", "morris", "linear"), **extra)
    if ny > 12:
        assert stripe_count(fields, box, settings) >= 4
    density = "integrator" in extra
    gather = passes(fields, box, dataclasses.replace(settings, pairs_once=False), density)
    assert_same_sums(gather, passes(fields, box, settings, density), f"variable h {extra} ny {ny} {periodic_y}")


def periodic_box(n_side: int, seed: int = 3):
    """A jittered, moving, all-FLUID periodic box of n_side^2 particles of unit spacing 1 / n_side."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / n_side
    g = (np.arange(n_side) + 0.5) * dx
    pos = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + rng.uniform(-0.2, 0.2, (n_side * n_side, 2)) * dx
    n = len(pos)
    fields = dict(pos=pos % 1.0, vel=rng.normal(0.0, 0.1, (n, 2)), rho=1.0 + rng.normal(0.0, 0.01, n),
                  mass=np.full(n, dx * dx), kind=np.zeros(n))
    settings = SolverSettings(kernel="quintic", viscosity="morris", eos="linear", h=1.1 * dx, cs=10.0, nu=0.01)
    return fields, Box((0.0, 0.0), (1.0, 1.0), (True, True)), settings


def test_the_pair_terms_conserve_momentum():
    """Summed over a periodic box of 21 cell rows (four stripes, the last of 9 rows; pairs across both periodic
    edges), m (a_pressure + a_viscous) vanishes: each pair adds equal and opposite parts.  A sign or a mass
    swapped between the pair's two sides would leave a sum of the size of one particle's.  The sums are the
    gather's."""
    fields, box, settings = periodic_box(36)
    once = passes(fields, box, settings)
    assert_same_sums(passes(fields, box, dataclasses.replace(settings, pairs_once=False)), once, "periodic box")
    acc_p, acc_v, _drho, _r2 = once
    total = (fields["mass"][:, None] * (acc_p + acc_v)).sum(axis=0)
    scale = (fields["mass"][:, None] * np.abs(acc_p + acc_v)).sum(axis=0)
    assert np.all(np.abs(total) < 1e-13 * scale), (total, scale)


def test_the_stripes_of_one_phase_write_disjoint_rows():
    """For every grid height and reach a walk can have (a periodic axis holds at least 2 reach + 1 cells): the stripes
    cover the rows, and the rows each writes (its own, the reach rows above it, and for the first stripe of a periodic
    axis the last reach rows, which a pair across the lower edge reaches) are disjoint within each parity, the
    stripes that run side by side."""
    for reach in range(1, 5):
        for periodic in (False, True):
            for ny in range(2 * reach + 1 if periodic else 1, 80):
                count, height = stripe_rows(ny, reach, periodic)
                bounds = [(s * height, ny if s == count - 1 else (s + 1) * height) for s in range(count)]
                assert bounds[0][0] == 0 and bounds[-1][1] == ny
                assert all(bounds[s][1] == bounds[s + 1][0] for s in range(count - 1))
                writes = []
                for lo, hi in bounds:
                    rows = set(range(lo, min(hi + reach, ny)))
                    if periodic and lo < reach:
                        rows |= set(range(ny - reach, ny))
                    writes.append(rows)
                for parity in range(2):
                    same = writes[parity::2]
                    for i in range(len(same)):
                        for j in range(i + 1, len(same)):
                            assert not same[i] & same[j], (ny, reach, periodic, parity, i, j)


THREADS_CHECK = """
import sys
import numba
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_pairs_once import passes, periodic_box
assert numba.config.NUMBA_NUM_THREADS == 2, numba.config.NUMBA_NUM_THREADS
from test_pairs_once import ANTUONO_ADAMI, mixed_h_scene, settings_for
import dataclasses
cases = [(*periodic_box(44), False)]
for periodic_y in (False, True):
    fields, box = mixed_h_scene(60, periodic_y)
    cases.append((fields, box, dataclasses.replace(settings_for("quintic", "takeda", "linear"), **ANTUONO_ADAMI), True))
for fields, box, settings, density in cases:
    numba.set_num_threads(1)
    one = passes(fields, box, settings, density)
    numba.set_num_threads(2)
    two = passes(fields, box, settings, density)
    for i, (x, y) in enumerate(zip(one, two, strict=True)):
        assert np.array_equal(x, y), f"output {i} differs between 1 and 2 threads"
print("same")
"""


def test_the_stripes_give_the_same_bits_on_any_thread_count():
    """A periodic box of 26 cell rows (six stripes, three in parallel a phase), and the walled and the periodic scene
    with walls or not, the disk, both buffers and a smoothing length per particle on four or more stripes (the full
    and the density pass): 1 and 2 threads give the same bits."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    p = subprocess.run([sys.executable, "-c", THREADS_CHECK, str(Path(__file__).parent)], capture_output=True,
                       text=True, env=env, timeout=600)
    assert p.returncode == 0 and p.stdout.strip() == "same", p.stdout + p.stderr
