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


@pytest.mark.parametrize("extra", [{}, {"density": "delta", "integrator": "kdk", "delta_form": "antuono",
                                        "wall": "adami"}], ids=["paper", "antuono_adami"])
def test_each_pair_once_with_a_smoothing_length_per_particle(extra):
    """The reference scene with h growing 1.5 times from left to right (each pair at h_ab = (h_a + h_b) / 2, the
    delta-SPH term at the particle's own h): the once walk's sums are the gather's."""
    fields, box = channel_scene()
    settings = dataclasses.replace(settings_for("quintic", "morris", "linear"), **extra)
    fields = {**fields, "h": settings.h * (1.0 + 0.5 * fields["pos"][:, 0] / box.length[0])}
    density = "integrator" in extra
    gather = passes(fields, box, dataclasses.replace(settings, pairs_once=False), density)
    assert_same_sums(gather, passes(fields, box, settings, density), f"variable h {extra}")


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


@pytest.mark.parametrize("ny,periodic", [(3, True), (8, True), (21, True), (21, False), (40, True)])
def test_the_stripes_cover_the_rows_and_are_even_where_y_wraps(ny, periodic):
    """Each stripe holds at least 2 reach rows (one pair's rows reach into the next stripe only), they cover the
    grid, and where y is periodic their number is even (a pair across the lower edge writes the last stripe)."""
    count, height = stripe_rows(ny, 2, periodic)
    bounds = [(s * height, ny if s == count - 1 else (s + 1) * height) for s in range(count)]
    assert bounds[0][0] == 0 and bounds[-1][1] == ny
    assert all(lo < hi and (hi - lo >= 4 or count == 1) for lo, hi in bounds)
    assert all(bounds[s][1] == bounds[s + 1][0] for s in range(count - 1))
    assert count == 1 or not periodic or count % 2 == 0


THREADS_CHECK = """
import sys
import numba
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_pairs_once import passes, periodic_box
assert numba.config.NUMBA_NUM_THREADS == 2, numba.config.NUMBA_NUM_THREADS
fields, box, settings = periodic_box(44)
numba.set_num_threads(1)
one = passes(fields, box, settings)
numba.set_num_threads(2)
two = passes(fields, box, settings)
for i, (x, y) in enumerate(zip(one, two, strict=True)):
    assert np.array_equal(x, y), f"output {i} differs between 1 and 2 threads"
print("same")
"""


def test_the_stripes_give_the_same_bits_on_any_thread_count():
    """A periodic box of 26 cell rows (six stripes, three in parallel a phase): 1 and 2 threads give the same bits."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    p = subprocess.run([sys.executable, "-c", THREADS_CHECK, str(Path(__file__).parent)], capture_output=True,
                       text=True, env=env, timeout=600)
    assert p.returncode == 0 and p.stdout.strip() == "same", p.stdout + p.stderr
