"""The rest pressure's part of the body force (sphstudy.solver.forces), against the pair loop and NumPy."""
import numpy as np
import pytest

from sphstudy.config import derive
from sphstudy.registry import BOUNDARY, FLUID
from sphstudy.run import cylinder_run
from sphstudy.solver.kernels import evaluate

CASE = dict(resolution=10, side=5.0, re=60.0, t_end=1.0)


def _disordered_run(seed=3, **overrides):
    """The tiny cylinder case with its fluid jittered by 0.15 dx and densities spread by 1 %: no
    symmetry is left, so a uniform pressure gives the discrete sum a net force."""
    case = derive(dict(CASE, **overrides))
    run = cylinder_run(case)
    p = run.scene.particles
    rng = np.random.default_rng(seed)
    fluid = p.kind[: p.n] == FLUID
    p.pos[: p.n][fluid] += rng.uniform(-0.15, 0.15, (int(fluid.sum()), 2)) * case.dx
    p.rho[: p.n] *= 1.0 + rng.uniform(-0.01, 0.01, p.n)
    run.backend.solver.compute_rhs()
    return case, run


def test_symmetric_lattice_has_no_uniform_pressure_drag():
    case = derive(CASE)
    run = cylinder_run(case)
    run.backend.solver.compute_rhs()
    fx, fy = run.backend.solver.body_force_uniform()
    assert abs(fx) < 1e-9 * case.p0 and abs(fy) < 1e-9 * case.p0  # the start is symmetric in x and y


def test_uniform_part_matches_a_numpy_sum():
    case, run = _disordered_run()
    p, s = run.scene.particles, run.backend.solver
    body = np.nonzero(p.kind[: p.n] == BOUNDARY)[0]
    fluid = np.nonzero(p.kind[: p.n] == FLUID)[0]
    rx = p.pos[body, 0][:, None] - p.pos[fluid, 0][None, :]
    ry = p.pos[body, 1][:, None] - p.pos[fluid, 1][None, :]
    r = np.hypot(rx, ry)
    inside = (r < case.support) & (r > 0)
    _, dwdr, _ = evaluate(case.kernel, np.where(inside, r, case.h), case.h, 2)
    f_grad = np.where(inside, dwdr / np.where(inside, r, 1.0), 0.0)
    rho_b, rho_f = p.rho[body][:, None], p.rho[fluid][None, :]
    coef = p.mass[fluid][None, :] * case.p0 * (1 / rho_b**2 + 1 / rho_f**2) * f_grad
    expected = -np.column_stack([(coef * rx).sum(axis=1), (coef * ry).sum(axis=1)])
    assert np.allclose(s.acc_uniform[body], expected, rtol=1e-10, atol=1e-12 * case.p0)
    fx, _ = s.body_force_uniform()
    assert abs(fx) > 1e-3 * case.p0 * case.diameter  # the disorder does give the sum a net force


@pytest.mark.parametrize("kernel", ["quintic", "wendland"])
def test_force_less_uniform_part_does_not_depend_on_the_background_pressure(kernel):
    """Eq. (5) with two background pressures: the pressure force changes by the uniform part's change
    and by nothing else (the pair loop and forces.py carry the same P0 term)."""
    forces = []
    for beta in (0.07, 0.5):
        _, run = _disordered_run(beta=beta, kernel=kernel)
        fpx, fpy, _, _ = run.backend.solver.body_force()
        f0x, f0y = run.backend.solver.body_force_uniform()
        forces.append((fpx, fpy, f0x, f0y))
    (a_px, a_py, a_0x, a_0y), (b_px, b_py, b_0x, b_0y) = forces
    assert abs(b_px - a_px) > 1e-3  # the background pressure does move the absolute pressure force
    assert b_px - b_0x == pytest.approx(a_px - a_0x, rel=1e-9, abs=1e-9)
    assert b_py - b_0y == pytest.approx(a_py - a_0y, rel=1e-9, abs=1e-9)


def test_ring_integral_of_an_analytic_field():
    """The circle integral of the traction (sphstudy.solver.probes.ring_force) on fields whose answer is known by
    the divergence theorem: gauge pressure G x gives -G pi r^2 in x (the pressure part); u = (y^2, 0) gives
    mu lap u over the disc, 2 mu pi r^2 in x, and no momentum flux (u_x u.n integrates to the x-derivative of
    y^4); nothing in y.  Interpolation and gradients from a jittered lattice, so the kernel sums are checked,
    not assumed."""
    from sphstudy.registry import EOS, KERNELS
    from sphstudy.solver.probes import ring_force

    dx, h, cs, rho0, p0, mu, grad_p, radius = 0.02, 0.026, 10.0, 1.0, 7.0, 0.05, 0.8, 0.5
    xs = np.arange(-1.0, 1.0, dx) + 0.5 * dx
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    pos = np.column_stack([gx.ravel(), gy.ravel()]) + np.random.default_rng(1).normal(0, 0.05 * dx, (xs.size**2, 2))
    x, y = pos.T
    rho = rho0 + grad_p * x / cs**2  # background EOS: P - P(rho0) = cs^2 (rho - rho0)
    vel = np.c_[y * y, np.zeros_like(y)]
    mass = rho * dx * dx
    kind = np.zeros(len(pos), dtype=np.int8)
    code = KERNELS.code("quintic")
    fpx, fpy, frx, fry = ring_force((0.0, 0.0), radius, dx, pos, vel, rho, mass, kind, len(pos), code, h, 3 * h,
                                    EOS.code("background"), rho0, cs, p0, mu)
    area = np.pi * radius**2
    assert fpx == pytest.approx(-grad_p * area, rel=0.01)
    assert frx == pytest.approx(2 * mu * area, rel=0.02)
    assert abs(fpy) < 0.01 * grad_p * area and abs(fry) < 0.02 * 2 * mu * area
