"""Smoothing kernels of the paper, Eqs. (10)-(13), as small compiled scalar functions.

Every kernel is written as W(r, h) = sigma_d / h^d * f(q), q = r / h, with the dimensionless
shape f and the normalisation sigma_d.  The hot loop needs F = (1/r) dW/dr (so that
grad_a W_ab = F x_ab) and, for the Takeda and incompressible viscosities, d2W/dr2.

Normalisations were checked by integrating each kernel (tests/test_kernels.py).  Two printed
constants are wrong: the 2D quintic spline needs 7/(478 pi), not 7/(47 pi); the 3D Wendland C2
in the form (1 - q/2)^4 (2q + 1) needs 21/(16 pi), not 7/(8 pi).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..registry import KERNELS

QUADRATIC, CUBIC, WENDLAND, QUINTIC = (KERNELS.code(n) for n in ("quadratic", "cubic", "wendland", "quintic"))

#: support radius in units of h, indexed by kernel code
SUPPORT = np.array([2.0, 2.0, 2.0, 3.0])

#: sigma_d indexed [kernel code, dim - 1]
SIGMA = np.array(
    [
        [1.0, 2.0 / math.pi, 5.0 / (4.0 * math.pi)],
        [2.0 / 3.0, 10.0 / (7.0 * math.pi), 1.0 / math.pi],
        [3.0 / 4.0, 7.0 / (4.0 * math.pi), 21.0 / (16.0 * math.pi)],
        [1.0 / 120.0, 7.0 / (478.0 * math.pi), 1.0 / (120.0 * math.pi)],
    ]
)


@nb.njit(inline="always", error_model="numpy")
def shape(code, q):
    """Dimensionless kernel shape f(q) and its derivatives f'(q), f''(q); zero outside the support.

    quadratic: paper Eq. (10) (Johnson et al. 1996); cubic: Eq. (11) (Monaghan 1988);
    wendland: Eq. (12) (Wendland 1995, C2); quintic: Eq. (13) (Schoenberg 1946, Morris et al. 1997).
    The piecewise splines are written as sums of truncated powers max(k - q, 0)^p, which equal
    the printed pieces and compile without data-dependent branches (q is random from pair to
    pair, so branches on it mispredict).  Inlined rather than cached on its own: a cached callee
    is linked as object code whose rounding depended on which caller filled the cache first, so
    two walks of the same sum differed in the last bits from run to run.
    """
    if code == 0:
        inside = 1.0 if q < 2.0 else 0.0
        return inside * (0.1875 * q * q - 0.75 * q + 0.75), inside * (0.375 * q - 0.75), inside * 0.375
    elif code == 1:
        t2 = max(2.0 - q, 0.0)
        t1 = max(1.0 - q, 0.0)
        return 0.25 * t2 * t2 * t2 - t1 * t1 * t1, -0.75 * t2 * t2 + 3.0 * t1 * t1, 1.5 * t2 - 6.0 * t1
    elif code == 2:
        t = max(1.0 - 0.5 * q, 0.0)
        t2 = t * t
        return t2 * t2 * (2.0 * q + 1.0), -5.0 * q * t2 * t, t2 * (10.0 * q - 5.0)
    t3 = max(3.0 - q, 0.0)
    t2 = max(2.0 - q, 0.0)
    t1 = max(1.0 - q, 0.0)
    s3 = t3 * t3
    s2 = t2 * t2
    s1 = t1 * t1
    f = s3 * s3 * t3 - 6.0 * s2 * s2 * t2 + 15.0 * s1 * s1 * t1
    d1 = -5.0 * s3 * s3 + 30.0 * s2 * s2 - 75.0 * s1 * s1
    d2 = 20.0 * s3 * t3 - 120.0 * s2 * t2 + 300.0 * s1 * t1
    return f, d1, d2


@nb.njit(cache=True, error_model="numpy")
def grad_factor(code, q):
    """f'(q) / q, the shape of F = (1/r) dW/dr.

    Finite as q -> 0 for the cubic, Wendland C2 and quintic spline (f'(0) = 0); the Wendland
    form needs no division.  Singular at q = 0 for the quadratic.
    """
    if code == 2:
        t = max(1.0 - 0.5 * q, 0.0)
        return -5.0 * t * t * t
    return shape(code, q)[1] / q


@nb.njit(inline="always")
def uniform_gradients(code, nr2, m, need_d2, norm, inv_h, fg, d2):
    """F = (1/r) dW/dr = ``norm`` f'(q) / q (into fg) and, with ``need_d2``, d2W/dr2 = ``norm`` f''(q) (into d2) at
    q = r / h of the m pairs of a neighbour list on one smoothing length (``norm`` = sigma / h^4 in 2D; paper Eqs.
    (10)-(13)).  One loop per kernel: inside each the compiler knows ``code``, folds the other kernels out of
    grad_factor and the loop is branch-free and vectorises."""
    # inside each branch LLVM knows code's value from the test itself; a literal instead would compile grad_factor
    # once per kernel and lengthen the first compile
    if code == 3:
        for j in range(m):
            fg[j] = norm * grad_factor(code, math.sqrt(nr2[j]) * inv_h)
    elif code == 2:
        for j in range(m):
            fg[j] = norm * grad_factor(code, math.sqrt(nr2[j]) * inv_h)
    elif code == 1:
        for j in range(m):
            fg[j] = norm * grad_factor(code, math.sqrt(nr2[j]) * inv_h)
    else:
        for j in range(m):
            fg[j] = norm * grad_factor(code, math.sqrt(nr2[j]) * inv_h)
    if need_d2:
        for j in range(m):
            d2[j] = norm * shape(code, math.sqrt(nr2[j]) * inv_h)[2]


@nb.njit(inline="always")
def mixed_gradients(code, nhs, nr2, m, need_d2, fg, d2):
    """F = (1/r) dW/dr (into fg) and, with ``need_d2``, d2W/dr2 (into d2) of the m pairs of a neighbour list at
    h_ab = (h_a + h_b) / 2 (``nhs``: h_a + h_b per pair, beside ``nr2``; 2D): the pair's kernel of the pair loop with
    a smoothing length per particle, symmetric in a and b (Vacondio et al. 2013).  One loop per kernel over
    contiguous rows, as the uniform walk has (sphstudy.solver.numba.step): inside each branch the compiler knows
    ``code`` and folds the other kernels out of grad_factor, so the loop is branch-free."""
    if code == 3:
        _mixed_gradient_loop(3, nhs, nr2, m, fg)
    elif code == 2:
        _mixed_gradient_loop(2, nhs, nr2, m, fg)
    elif code == 1:
        _mixed_gradient_loop(1, nhs, nr2, m, fg)
    else:
        _mixed_gradient_loop(0, nhs, nr2, m, fg)
    if need_d2:
        sigma = SIGMA[code, 1]
        for j in range(m):
            inv_hab = 2.0 / nhs[j]
            d2[j] = sigma * inv_hab * inv_hab * inv_hab * inv_hab * shape(code, math.sqrt(nr2[j]) * inv_hab)[2]


@nb.njit(inline="always")
def _mixed_gradient_loop(code, nhs, nr2, m, fg):
    sigma = SIGMA[code, 1]
    for j in range(m):
        inv_hab = 2.0 / nhs[j]
        fg[j] = sigma * inv_hab * inv_hab * inv_hab * inv_hab * grad_factor(code, math.sqrt(nr2[j]) * inv_hab)


@nb.njit(cache=True)
def kernel_w(code, r, h, dim):
    """W(r, h), dW/dr and d2W/dr2 for kernel ``code`` in ``dim`` dimensions (paper Eqs. (10)-(13))."""
    sigma = SIGMA[code, dim - 1] / h**dim
    f, d1, d2 = shape(code, r / h)
    return sigma * f, sigma * d1 / h, sigma * d2 / (h * h)


def evaluate(name: str, r, h: float = 1.0, dim: int = 2):
    """Vectorised W, dW/dr, d2W/dr2 for a kernel given by name; for plots and tests."""
    code = KERNELS.code(name)
    r = np.asarray(r, dtype=float)
    out = np.empty((3,) + r.shape)
    flat = r.ravel()
    for i, value in enumerate(flat):
        w, d1, d2 = kernel_w(code, value, h, dim)
        out[0].flat[i], out[1].flat[i], out[2].flat[i] = w, d1, d2
    return out[0], out[1], out[2]


def support_radius(name: str, h: float) -> float:
    """Kernel support radius (2h, or 3h for the quintic spline)."""
    return float(SUPPORT[KERNELS.code(name)] * h)
