"""The compiled right-hand side (Solver.compute_rhs) against the plain NumPy reference.

``sphstudy.solver.reference`` is written independently from the paper's printed formulas
(Eqs. (1)-(9) with the corrections of docs/numerics.md) as an all-pairs loop with minimum-image
distances.  Both must agree to round-off on a jittered, moving particle set with a straight
resting wall, a moving wall, a rotating disk of boundary particles with radial normals, inflow,
outflow and dead particles, for all 48 kernel x viscosity x EOS combinations.
"""
from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sphstudy.registry import BOUNDARY, DEAD, EOS, FLUID, INFLOW, KERNELS, OUTFLOW, VISCOSITIES
from sphstudy.solver.numba.core import Box, Particles, Solver, SolverSettings
from sphstudy.solver.reference import reference_rhs

DX = 0.1
RTOL = 1e-10


def channel_scene(seed: int = 0, ny: int = 12, periodic_y: bool = False):
    """Periodic-in-x channel: jittered fluid, resting bottom wall, moving top wall, rotating disk; ``ny`` fluid rows;
    with ``periodic_y`` no walls and y periodic too."""
    rng = np.random.default_rng(seed)
    nx, layers = 16, 0 if periodic_y else 4
    lx, ly = nx * DX, ny * DX
    xs = (np.arange(nx) + 0.5) * DX
    gx, gy = np.meshgrid(xs, (np.arange(ny) + 0.5) * DX)
    fluid = np.c_[gx.ravel(), gy.ravel()]
    centre = np.array([0.5 * lx, 0.5 * ly])
    radius = 1.6 * DX  # disk surface
    fluid = fluid[np.hypot(*(fluid - centre).T) > radius + 0.5 * DX]
    fluid += rng.uniform(-0.2, 0.2, fluid.shape) * DX
    nf = len(fluid)
    pos, kind, normal, depth, vel = [fluid], [np.full(nf, FLUID)], [np.zeros((nf, 2))], [np.zeros(nf)], []
    vel.append(np.c_[0.3 * np.sin(2 * np.pi * fluid[:, 1] / ly) + 0.1 * rng.standard_normal(nf),
                     0.2 * np.cos(2 * np.pi * fluid[:, 0] / lx) + 0.1 * rng.standard_normal(nf)])
    for k in range(layers):  # walls: surface half a spacing from the first layer
        d = (k + 0.5) * DX
        for y, ny_sign, u in ((-d, 1.0, 0.0), (ly + d, -1.0, 0.5)):
            pos.append(np.c_[xs, np.full(nx, y)])
            kind.append(np.full(nx, BOUNDARY))
            normal.append(np.tile([0.0, ny_sign], (nx, 1)))
            depth.append(np.full(nx, d))
            vel.append(np.tile([u, 0.0], (nx, 1)))
    omega = 0.7
    for ring_r in (1.1 * DX, 0.4 * DX):  # rotating disk of boundary particles
        m = max(int(round(2 * np.pi * ring_r / DX)), 3)
        th = 2 * np.pi * (np.arange(m) + 0.3) / m
        rad = np.c_[np.cos(th), np.sin(th)]
        pos.append(centre + ring_r * rad)
        kind.append(np.full(m, BOUNDARY))
        normal.append(rad)
        depth.append(np.full(m, radius - ring_r))
        vel.append(omega * ring_r * np.c_[-rad[:, 1], rad[:, 0]])
    pos, kind = np.concatenate(pos), np.concatenate(kind)
    normal, depth, vel = np.concatenate(normal), np.concatenate(depth), np.concatenate(vel)
    # relabel fluid columns as inflow / outflow buffers and kill two particles
    is_fluid = kind == FLUID
    kind[is_fluid & (pos[:, 0] < 2 * DX)] = INFLOW
    kind[is_fluid & (pos[:, 0] > lx - 2 * DX)] = OUTFLOW
    kind[[3, 57]] = DEAD
    n = len(pos)
    rho = 1.0 + 0.02 * rng.standard_normal(n)
    mass = DX * DX * (1.0 + 0.05 * rng.uniform(-1, 1, n))
    box = Box(lo=(0.0, -layers * DX), length=(lx, ly + 2 * layers * DX), periodic=(True, periodic_y))
    return dict(pos=pos, vel=vel, rho=rho, mass=mass, kind=kind, normal=normal, depth=depth), box


def periodic_scene(seed: int = 1):
    """Fully periodic box of jittered fluid around a resting disk of boundary particles."""
    fields, _ = channel_scene(seed)
    keep = (fields["pos"][:, 1] > 0) & (fields["pos"][:, 1] < 12 * DX)
    fields = {k: v[keep].copy() for k, v in fields.items()}
    fields["kind"][fields["kind"] != BOUNDARY] = FLUID
    fields["vel"][fields["kind"] == BOUNDARY] = 0.0
    box = Box(lo=(0.0, 0.0), length=(16 * DX, 12 * DX), periodic=(True, True))
    return fields, box


def settings_for(kernel, viscosity, eos):
    return SolverSettings(kernel=kernel, viscosity=viscosity, eos=eos, h=1.2 * DX, cs=10.0, nu=0.05,
                          rho0=1.0, p0=0.07 * 100.0, beta_max=1.5)


def numba_rhs(fields, box, settings):
    p = Particles(**{k: v.copy() for k, v in fields.items()})
    solver = Solver(settings, box, p)
    solver.compute_rhs()
    return solver.acc_p[: p.n].copy(), solver.acc_v[: p.n].copy(), solver.drho[: p.n].copy()


def assert_close(got, want, label):
    scale = np.abs(want).max()
    assert scale > 0, f"{label}: reference is identically zero"
    err = np.abs(got - want).max() / scale
    assert err <= RTOL, f"{label}: max relative difference {err:.3e} > {RTOL}"


COMBOS = list(itertools.product(KERNELS.names, VISCOSITIES.names, EOS.names))


def test_scene_has_every_kind():
    fields, box = channel_scene()
    kinds = set(fields["kind"].tolist())
    assert kinds == {FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD}
    assert 200 <= len(fields["pos"]) <= 500


@pytest.mark.parametrize("kernel,viscosity,eos", COMBOS)
def test_numba_rhs_matches_reference(kernel, viscosity, eos):
    fields, box = channel_scene()
    s = settings_for(kernel, viscosity, eos)
    got = numba_rhs(fields, box, s)
    want = reference_rhs(**fields, settings=s, box=box)
    for g, w, label in zip(got, want, ("acc_p", "acc_v", "drho"), strict=True):
        assert_close(g, w, f"{kernel}/{viscosity}/{eos} {label}")
    # inflow/outflow/dead rows are zero; boundary rows are not
    k = fields["kind"]
    for g in got:
        assert not np.any(g[np.isin(k, (INFLOW, OUTFLOW, DEAD))])
    assert np.abs(got[1][k == BOUNDARY]).max() > 0


@pytest.mark.parametrize("kernel", KERNELS.names)
def test_numba_rhs_matches_reference_doubly_periodic(kernel):
    fields, box = periodic_scene()
    s = settings_for(kernel, "takeda", "linear")
    got = numba_rhs(fields, box, s)
    want = reference_rhs(**fields, settings=s, box=box)
    for g, w, label in zip(got, want, ("acc_p", "acc_v", "drho"), strict=True):
        assert_close(g, w, f"{kernel} periodic {label}")


def test_reference_sees_the_mirrored_wall():
    """The no-slip factor matters: with beta_max = 1 (no mirroring) the viscous sums change."""
    fields, box = channel_scene()
    s = settings_for("quintic", "morris", "background")
    s1 = SolverSettings(**{**s.__dict__, "beta_max": 1.0})
    a = reference_rhs(**fields, settings=s, box=box)[1]
    b = numba_rhs(fields, box, s1)[1]
    assert np.abs(a - b).max() > 1e-3 * np.abs(a).max()


THREADS_CHECK = """
import sys
import numba
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_rhs_reference import channel_scene, numba_rhs, settings_for
assert numba.config.NUMBA_NUM_THREADS == 2, numba.config.NUMBA_NUM_THREADS
fields, box = channel_scene()
s = settings_for(*sys.argv[2:5])
numba.set_num_threads(1)
one = numba_rhs(fields, box, s)
numba.set_num_threads(2)
two = numba_rhs(fields, box, s)
for i, (x, y) in enumerate(zip(one, two, strict=True)):
    assert np.array_equal(x, y), f"output {i} differs between 1 and 2 threads"
print("same")
"""


@pytest.mark.parametrize("kernel,viscosity,eos", [("quintic", "morris", "background"),
                                                  ("wendland", "takeda", "ideal_gas"),
                                                  ("cubic", "incompressible", "linear")])
def test_thread_count_does_not_change_results(kernel, viscosity, eos):
    """1 and 2 Numba threads give the same right-hand side, bit for bit (in a process started with
    NUMBA_NUM_THREADS=2, whatever this one has)."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    p = subprocess.run([sys.executable, "-c", THREADS_CHECK, str(Path(__file__).parent), kernel, viscosity, eos],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0 and p.stdout.strip() == "same", p.stdout + p.stderr
