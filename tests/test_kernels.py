"""Kernels of the paper, Eqs. (10)-(13), in 2D and 3D (sphstudy.solver.kernels).

Normalisation (integral of W = 1) and first moment of the gradient (integral of x_i dW/dx_j =
-delta_ij) by product quadrature in polar / spherical coordinates (Gauss-Legendre in r on each
polynomial piece, so the radial integrals are exact up to round-off; Gauss-Legendre in cos(theta)
and the trapezoidal rule in the angles, exact for the trigonometric polynomials x_i x_j / r^2);
compact support; derivatives against finite differences of W; and agreement with the independent
piecewise implementation in sphstudy.solver.reference.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sphstudy.registry import KERNELS
from sphstudy.solver import reference
from sphstudy.solver.kernels import SUPPORT, evaluate, kernel_w

H = 0.7  # any h: the tests must not depend on h = 1
CASES = [(name, dim) for name in KERNELS.names for dim in (2, 3)]


def radial_nodes(name: str, h: float, n_per_piece: int = 12):
    """Gauss-Legendre nodes and weights on [0, R] split at the kernel's break points (integer q)."""
    support = SUPPORT[KERNELS.code(name)]
    x, w = np.polynomial.legendre.leggauss(n_per_piece)
    nodes, weights = [], []
    for k in range(int(support)):
        a, b = k * h, (k + 1) * h
        nodes.append(0.5 * (b - a) * x + 0.5 * (a + b))
        weights.append(0.5 * (b - a) * w)
    return np.concatenate(nodes), np.concatenate(weights)


def direction_nodes(dim: int):
    """Unit vectors and weights of a quadrature on the unit circle / sphere (weights sum to 2 pi / 4 pi)."""
    if dim == 2:
        m = 16
        th = 2 * np.pi * (np.arange(m) + 0.25) / m
        return np.c_[np.cos(th), np.sin(th)], np.full(m, 2 * np.pi / m)
    mu, wmu = np.polynomial.legendre.leggauss(8)
    m = 16
    ph = 2 * np.pi * (np.arange(m) + 0.25) / m
    mu_g, ph_g = np.meshgrid(mu, ph, indexing="ij")
    s = np.sqrt(1 - mu_g**2)
    dirs = np.stack([s * np.cos(ph_g), s * np.sin(ph_g), mu_g], axis=-1).reshape(-1, 3)
    weights = (wmu[:, None] * np.full(m, 2 * np.pi / m)[None, :]).ravel()
    return dirs, weights


def moments(name: str, dim: int, h: float = H):
    """(integral of W dV, tensor integral of x_i dW/dx_j dV) by product quadrature."""
    r, wr = radial_nodes(name, h)
    w, dw, _ = evaluate(name, r, h, dim)
    dirs, wd = direction_nodes(dim)
    jac = wr * r ** (dim - 1)
    integral = np.sum(jac * w) * wd.sum()
    # x_i dW/dx_j = r n_i n_j dW/dr
    tensor = np.einsum("r,d,di,dj->ij", jac * r * dw, wd, dirs, dirs)
    return integral, tensor


@pytest.mark.parametrize("name,dim", CASES)
def test_unit_integral(name, dim):
    integral, _ = moments(name, dim)
    assert abs(integral - 1.0) < 1e-3, f"{name} {dim}D: integral of W = {integral}"


@pytest.mark.parametrize("name,dim", CASES)
def test_first_moment_of_gradient_is_minus_identity(name, dim):
    _, tensor = moments(name, dim)
    np.testing.assert_allclose(tensor, -np.eye(dim), atol=1e-3, err_msg=f"{name} {dim}D")


def test_unit_integral_detects_the_printed_constants():
    """The printed 7/(47 pi) (2D quintic) and 7/(8 pi) (3D Wendland) would fail the unit test."""
    integral_q, _ = moments("quintic", 2)
    assert abs(integral_q * (7 / (47 * math.pi)) / (7 / (478 * math.pi)) - 1.0) > 1.0
    integral_w, _ = moments("wendland", 3)
    assert abs(integral_w * (7 / (8 * math.pi)) / (21 / (16 * math.pi)) - 1.0) > 0.3


@pytest.mark.parametrize("name,dim", CASES)
def test_zero_beyond_support(name, dim):
    support = SUPPORT[KERNELS.code(name)] * H
    r = support * np.linspace(1.0 + 1e-12, 3.0, 41)
    w, dw, d2w = evaluate(name, r, H, dim)
    assert np.all(w == 0) and np.all(dw == 0) and np.all(d2w == 0)
    # and positive just inside (the kernels are positive on their support)
    assert evaluate(name, [0.999 * support], H, dim)[0][0] > 0


@pytest.mark.parametrize("name,dim", CASES)
def test_derivatives_match_finite_differences(name, dim):
    code = KERNELS.code(name)
    support = SUPPORT[code]
    q = np.linspace(0.01, support - 0.01, 157)
    q = q[np.abs(q - np.round(q)) > 0.005]  # stay off the break points of the splines
    r = q * H
    eps = 1e-4 * H
    w, dw, d2w = evaluate(name, r, H, dim)
    wp, _, _ = evaluate(name, r + eps, H, dim)
    wm, _, _ = evaluate(name, r - eps, H, dim)
    fd1 = (wp - wm) / (2 * eps)
    fd2 = (wp - 2 * w + wm) / eps**2
    np.testing.assert_allclose(dw, fd1, rtol=0, atol=1e-6 * np.abs(dw).max())
    np.testing.assert_allclose(d2w, fd2, rtol=0, atol=1e-4 * np.abs(d2w).max())


@pytest.mark.parametrize("name,dim", CASES)
def test_kernel_w_matches_independent_reference(name, dim):
    """The truncated-power forms of kernels.py equal the printed piecewise forms (reference.py)."""
    code = KERNELS.code(name)
    r = np.linspace(0.0, 1.2 * SUPPORT[code] * H, 97)[1:]
    for ri in r:
        got = kernel_w(code, ri, H, dim)
        want = reference.kernel(name, ri, H, dim)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * abs(reference.kernel(name, 1e-3, H, dim)[0]))


@pytest.mark.parametrize("name,dim", CASES)
def test_value_at_origin(name, dim):
    """W(0) = alpha_d f(0): f(0) = 3/4 (quadratic), 1 (cubic, Wendland), 66 (quintic spline)."""
    f0 = {"quadratic": 0.75, "cubic": 1.0, "wendland": 1.0, "quintic": 66.0}[name]
    w0 = kernel_w(KERNELS.code(name), 0.0, H, dim)[0]
    assert w0 == pytest.approx(reference.alpha_d(name, H, dim) * f0, rel=1e-13)
