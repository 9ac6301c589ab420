"""Particle shifting: an optional remedy for the lattice disorder of plain WCSPH (off by default).

The paper's method moves the particles with the flow only.  Where the flow stretches the
particle arrangement (the hyperbolic stagnation points of the Taylor-Green vortex: spacing
exp(-2 pi U t) dx along the compressive direction, 0.5 dx by t = 0.11 at U = 1) the kernel sums
lose their consistency, the continuity equation reports a spurious compression and the pressure
term decelerates the flow (tests/test_taylor_green.py).  Shifting moves each FLUID particle a
little, every step, down the gradient of the particle concentration, which keeps the
arrangement near-isotropic; the particle keeps its velocity and density (no Taylor correction).

    "fickian"  the delta+-SPH shift of Sun et al. 2017 (Comput. Methods Appl. Mech. Engrg. 315),
               a form of the Fickian shift of Lind et al. 2012 (J. Comput. Phys. 231):

        delta r_a = -D sum_b [1 + R (W_ab / W(dx_a))^n] grad_a W_ab  m_b / rho_b,
        D = coef * h * |u|max * dt,

    per step.  Sun et al. write D = CFL Ma (2h)^2, which is coef = 4 if CFL = dt Cs / h and
    Ma = |u|max / Cs; measured, coef = 4 is too weak for the Taylor-Green vortex at dt = 0.25 h / Cs
    (decay rate 1.26 x analytic at t = 0.15), coef = 16 holds it within 0.5% (the default).
    R = 0.2, n = 4 (the anti-clumping term of Monaghan 2000, as Sun et al. use it);
    dx_a = sqrt(m_a / rho0), the initial spacing.  |delta r_a| is capped at ``cap`` (the
    solver passes shift_cap * h): a safety limit of ours.

    Stability: the shift is an explicit diffusion of the particle positions, with D / h^2 =
    coef * (dt Cs / h) * Ma per step; above a kernel-dependent limit it overshoots and feeds
    energy into the flow.  Measured at dt = 0.25 h / Cs, Ma = 0.1 (Taylor-Green, 50 x 50):
    quintic h = 1.1 dx stable at coef 32, unstable at 64; Wendland h = 1.3 dx stable at 8
    (decay rate 1.10 x analytic), unstable at 16.  The cap does not prevent that overshoot.

Neighbours b are all live particles (walls fill the support near boundaries); only FLUID
particles move, and not those with an INFLOW or OUTFLOW particle inside their support: the
concentration gap at a buffer interface would push fluid into the buffers.  Measured in the
default cylinder case (Re 20, D/dx 12) without that rule: the fluid count fell 9% by t* = 7.6 and
the density bound stopped the run; with it the run reaches t* = 30, but it is no improvement
there: Cd over t* 18-30 is 2.75 +- 1.07 (std) against the plain method's 2.78 +- 0.14, the
largest density error 0.16 (plain 0.11) and the fluid count fell 5% (plain 0.3%); the closest
pair distance ratio stays above 0.51 (plain 0.31).  Not recommended for the cylinder as it is.
There is no free-surface treatment: free-surface flows need one.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .cells import MASS, RHO, VOL, VX, VY, X, Y, grid_neighbour, neighbour_cell
from .kernels import SIGMA, shape

FLUID, BOUNDARY_KIND, INFLOW, OUTFLOW = 0, 1, 2, 3
SHIFTS = ("none", "fickian")
#: R of the anti-clumping term 1 + R (W_ab / W(dx))^4 of the shift (Monaghan 2000; Sun et al. 2017's R and n)
R_CLUMP = 0.2


@nb.njit(cache=True, parallel=True, error_model="numpy")
def fickian_shift(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h, support,
                  order, coef_d, r_clump, rho0, cap, out):
    """delta r_a = -D sum_b [1 + R (W_ab / W(dx_a))^4] grad_a W_ab V_b for every FLUID particle
    (Sun et al. 2017, after Lind et al. 2012), |delta r_a| <= cap, written to ``out`` in particle
    order (zero next to INFLOW/OUTFLOW particles); ``coef_d`` is D, ``r_clump`` is R (the power,
    4, is written out as products).
    ``fields``/``skind`` are the cell-ordered arrays of gather_sorted."""
    n = fields.shape[0]
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    norm_f = sigma * inv_h * inv_h
    support2 = support * support
    for a in nb.prange(n):
        if skind[a] != FLUID:
            continue
        xa = fields[a, X]
        ya = fields[a, Y]
        w0 = sigma * shape(kernel_code, np.sqrt(fields[a, MASS] / rho0) * inv_h)[0]
        inv_w0 = 1.0 / w0 if w0 > 0.0 else 0.0
        c = cell_sorted[a]
        sx_sum = 0.0
        sy_sum = 0.0
        near_open = False
        for oy in range(-reach, reach + 1):
            for ox in range(-reach, reach + 1):
                cell, sx, sy, usable = neighbour_cell(c, ox, oy, ncell, box_len, periodic)
                if not usable:
                    continue
                for b in range(cell_start[cell], cell_start[cell + 1]):
                    rx = xa - (fields[b, X] + sx)
                    ry = ya - (fields[b, Y] + sy)
                    r2 = rx * rx + ry * ry
                    if r2 >= support2 or r2 == 0.0:
                        continue
                    if skind[b] == INFLOW or skind[b] == OUTFLOW:
                        near_open = True
                    q = np.sqrt(r2) * inv_h
                    f, d1, _d2 = shape(kernel_code, q)  # q > 0 here, so F = sigma f'(q) / (q h^2)
                    ratio = sigma * f * inv_w0
                    ratio2 = ratio * ratio
                    weight = fields[b, VOL] * (1.0 + r_clump * ratio2 * ratio2) * norm_f * d1 / q
                    sx_sum += weight * rx
                    sy_sum += weight * ry
        dx = -coef_d * sx_sum
        dy = -coef_d * sy_sum
        if near_open:
            dx = 0.0
            dy = 0.0
        size = np.sqrt(dx * dx + dy * dy)
        if size > cap:
            dx *= cap / size
            dy *= cap / size
        i = order[a]
        out[i, 0] = dx
        out[i, 1] = dy


@nb.njit(cache=True)
def apply_shift(pos, kind, n, shift, lo, box_len, periodic):
    """Move FLUID particles by ``shift`` (other rows of ``shift`` are ignored); wrap periodic axes."""
    for i in range(n):
        if kind[i] != FLUID:
            continue
        for d in range(2):
            pos[i, d] += shift[i, d]
            if periodic[d]:
                if pos[i, d] < lo[d]:
                    pos[i, d] += box_len[d]
                elif pos[i, d] >= lo[d] + box_len[d]:
                    pos[i, d] -= box_len[d]


#: the regularisation slot's shift: how a shifted particle's fields follow it (Numerics.shift_correction)
SHIFT_CORRECTIONS = ("none", "taylor")
#: what the regularisation's shift does next to a wall (Numerics.shift_wall; delta_plus_shift's wall_rule)
SHIFT_WALL_RULES = ("free", "no_inward")
#: the regularisation's shift at the kernel's scale (Numerics.shift_mean): "kept" as computed, "removed" less its
#: Shepard average (``remove_shift_mean``)
SHIFT_MEANS = ("kept", "removed")


def shift_mean_row(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code, h,
                   support, order, shift, out_mean, out_beside):
    """One cell-ordered FLUID particle a of ``numerics.shift_mean=removed`` at one smoothing length h: the Shepard
    average (Shepard 1968) of the shift over its FLUID neighbours b (a included),
    <dr>_a = sum_b V_b W(r_ab, h) dr_b / sum_b V_b W(r_ab, h), ``shift`` and ``out_mean`` in particle order, and in
    ``out_beside`` the bits 1 where an INFLOW particle is within the support, 2 where an OUTFLOW one is, 4 where a
    wall (BOUNDARY) one is.  Written
    once as plain Python, compiled for the GPU (sphstudy.solver.cuda.sph.shift_mean_kernel) and for the CPU (the
    reference the numba engine's mean, sphstudy.solver.numba.shift_pass.kept_mean, is tested against)."""
    if skind[a] != FLUID:
        return
    inv_h = 1.0 / h
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    c = cell_sorted[a]
    sum_x = 0.0
    sum_y = 0.0
    sum_w = 0.0
    beside = 0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2:
                    continue
                kind_b = skind[b]
                if kind_b == INFLOW:
                    beside |= 1
                elif kind_b == OUTFLOW:
                    beside |= 2
                elif kind_b == BOUNDARY_KIND:
                    beside |= 4
                if kind_b != FLUID:
                    continue
                w = fields[b, VOL] * shape(kernel_code, math.sqrt(r2) * inv_h)[0]
                i = order[b]
                sum_x += w * shift[i, 0]
                sum_y += w * shift[i, 1]
                sum_w += w
    i = order[a]
    out_mean[i, 0] = sum_x / sum_w
    out_mean[i, 1] = sum_y / sum_w
    out_beside[i] = beside


def remove_shift_mean_row(i, shift, mean, beside, cap):
    """dr_i <- dr_i - <dr>_i for one FLUID row i: the shift less its Shepard average (``shift_mean_row``), then the
    shift's own rules again (no upstream part beside the inlet, ``beside`` & 1, no downstream part beside the
    outlet, ``beside`` & 2; at most ``cap``); a row with a wall particle within its support (``beside`` & 4)
    keeps the plain shift.  The delta+-SPH shift (Sun et al. 2017) moves each particle down the gradient of its
    concentration; where that gradient is smooth (a lattice strained by the flow, the edge of a refinement level)
    the whole neighbourhood drifts with it, a velocity that no equation carries: fluid volume moved through the
    boundary layer as a transpiration.  Less its mean the shift keeps what orders the particles, their motion
    relative to their neighbours, and drops the drift.  Beside a wall the wall particles' own concentration
    gradient, on the kernel's scale, is what holds the fluid at its distance from the wall, so it is kept there
    (docs/numerics.md).  Plain Python, compiled for the CPU (``remove_shift_mean``) and the GPU
    (sphstudy.solver.cuda.shift)."""
    side = int(beside[i])
    if (side & 4) != 0:
        return
    dx = shift[i, 0] - mean[i, 0]
    dy = shift[i, 1] - mean[i, 1]
    if (side & 1) != 0 and dx < 0.0:
        dx = 0.0
    if (side & 2) != 0 and dx > 0.0:
        dx = 0.0
    size = math.sqrt(dx * dx + dy * dy)
    if size > cap:
        dx *= cap / size
        dy *= cap / size
    shift[i, 0] = dx
    shift[i, 1] = dy


_remove_shift_mean_row_cpu = nb.njit(cache=True, inline="always")(remove_shift_mean_row)
_shift_mean_row_cpu = nb.njit(cache=True, error_model="numpy")(shift_mean_row)


@nb.njit(cache=True)
def remove_shift_mean(shift, mean, beside, fluid, cap):
    """``remove_shift_mean_row`` for every row where ``fluid`` (``cap`` one per row)."""
    for i in range(fluid.shape[0]):
        if fluid[i]:
            _remove_shift_mean_row_cpu(i, shift, mean, beside, cap[i])


@nb.njit(cache=True, parallel=True)
def shift_mean_by_rows(fields, skind, cell_start, cell_sorted, ncell, reach, periodic, box_len, kernel_code, h,
                       support, order, shift, out_mean, out_beside):
    """``shift_mean_row`` for every particle on the CPU, as the CUDA engine runs it."""
    for a in nb.prange(fields.shape[0]):
        _shift_mean_row_cpu(a, fields, skind, cell_start, cell_sorted, ncell[0], ncell[1], reach, periodic[0],
                            periodic[1], box_len[0], box_len[1], kernel_code, h, support, order, shift, out_mean,
                            out_beside)


def delta_plus_shift_row(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                         kernel_code, h, support, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift,
                         out_drho, out_dvel):
    """One cell-ordered particle a of the delta+-SPH shift of ``regularisation=shift`` (Sun, Colagrossi, Marrone &
    Zhang 2017, CMAME 315, Eq. (31)):
    delta r_a = -D sum_b [1 + R (W_ab / W(dx_a))^4] grad_a W_ab V_b over every live neighbour b, buffers included,
    |delta r_a| <= cap, for each FLUID particle, written to ``out_shift`` in particle order.

    Where the support holds a wall (BOUNDARY) particle, ``wall_rule`` (``SHIFT_WALL_RULES``) says what happens to
    the component of delta r_a along the normal n of the nearest one (``wall[:, :2]``, pointing into the fluid):
    0 "free" keeps it (the wall particles fill the support, so the concentration gradient already pushes fluid
    off a wall it comes too close to, and pulls it into a gap beside the wall); 1 "no_inward" removes it where
    it points into the wall, which leaves a gap beside the wall that the shift can no longer close.
    Where it holds an INFLOW particle a shift upstream (-x) is removed, where it holds an OUTFLOW particle a shift
    downstream (+x): the buffers lie upstream and downstream of the fluid, and the shift must neither push fluid
    into the inlet nor pull it out of the outlet.

    With ``taylor`` the shifted particle's density and velocity get the first-order Taylor correction
    phi(r + delta r) = phi + delta r . grad phi (Xu, Stansby & Laurence 2009; Sun et al. 2017 Section 3.2), the
    gradient renormalised over the fluid-phase neighbours (FLUID, INFLOW, OUTFLOW; Randles & Libersky 1996),
    grad phi_a = M_a^-1 sum_b V_b (phi_b - phi_a) grad_a W_ab, M_a = sum_b V_b (x_b - x_a) (x) grad_a W_ab, so it is
    exact for a linear field up to walls: ``out_drho``, ``out_dvel`` (particle order; zero without ``taylor``).

    Written once as plain Python with the grid as scalars, compiled for the GPU
    (sphstudy.solver.cuda.sph.delta_plus_shift_kernel) and for the CPU (``delta_plus_shift_by_rows``); its pair weight
    and result are the functions the numba engine's walk calls too.
    """
    if skind[a] != FLUID:
        return
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] * inv_h * inv_h
    norm_f = sigma * inv_h * inv_h
    support2 = support * support
    xa = fields[a, X]
    ya = fields[a, Y]
    rho_a = fields[a, RHO]
    vxa = fields[a, VX]
    vya = fields[a, VY]
    w0 = sigma * shape(kernel_code, math.sqrt(fields[a, MASS] / rho0) * inv_h)[0]
    inv_w0 = 1.0 / w0 if w0 > 0.0 else 0.0
    c = cell_sorted[a]
    sx_sum = 0.0
    sy_sum = 0.0
    near_in = False
    near_out = False
    wall_r2 = math.inf
    wnx = 0.0
    wny = 0.0
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    grx = 0.0
    gry = 0.0
    gux = 0.0
    guy = 0.0
    gvx = 0.0
    gvy = 0.0
    for oy in range(-reach, reach + 1):
        for ox in range(-reach, reach + 1):
            cell, sx, sy, usable = grid_neighbour(c, ox, oy, nx, ny, lx, ly, per_x, per_y)
            if not usable:
                continue
            for b in range(cell_start[cell], cell_start[cell + 1]):
                rx = xa - (fields[b, X] + sx)
                ry = ya - (fields[b, Y] + sy)
                r2 = rx * rx + ry * ry
                if r2 >= support2 or r2 == 0.0:
                    continue
                kind_b = skind[b]
                if kind_b == INFLOW:
                    near_in = True
                elif kind_b == OUTFLOW:
                    near_out = True
                elif kind_b != FLUID and r2 < wall_r2:
                    wall_r2 = r2
                    wnx = wall[b, 0]
                    wny = wall[b, 1]
                q = math.sqrt(r2) * inv_h
                f, d1, _d2 = shape(kernel_code, q)
                f_grad = norm_f * d1 / q  # (1/r) dW/dr: grad_a W_ab = f_grad (x_a - x_b)
                vol_b = fields[b, VOL]
                weight = shift_weight(f, f_grad, vol_b, sigma, inv_w0, r_clump)
                sx_sum += weight * rx
                sy_sum += weight * ry
                if taylor and kind_b != BOUNDARY_KIND:
                    cw = vol_b * f_grad
                    m00 -= cw * rx * rx
                    m01 -= cw * rx * ry
                    m11 -= cw * ry * ry
                    d_rho = fields[b, RHO] - rho_a
                    d_u = fields[b, VX] - vxa
                    d_v = fields[b, VY] - vya
                    grx += cw * d_rho * rx
                    gry += cw * d_rho * ry
                    gux += cw * d_u * rx
                    guy += cw * d_u * ry
                    gvx += cw * d_v * rx
                    gvy += cw * d_v * ry
    dx, dy, d_rho, d_u, d_v = shift_result(sx_sum, sy_sum, coef_d, wall_r2 < math.inf and wall_rule == 1, wnx, wny,
                                           near_in, near_out, cap, taylor, m00, m01, m11, grx, gry, gux, guy, gvx,
                                           gvy)
    i = order[a]
    out_shift[i, 0] = dx
    out_shift[i, 1] = dy
    out_drho[i] = d_rho
    out_dvel[i, 0] = d_u
    out_dvel[i, 1] = d_v


@nb.njit(cache=True, inline="always")
def shift_weight(f, f_grad, vol_b, sigma, inv_w0, r_clump):
    """The pair's weight V_b [1 + R (W_ab / W(dx_a))^4] (1/r) dW/dr of the delta+-SPH shift (Sun et al. 2017,
    Eq. (31)); W_ab / W(dx_a) = sigma f / W(dx_a).  Shared by both engines' walks."""
    ratio = sigma * f * inv_w0
    ratio2 = ratio * ratio
    return vol_b * (1.0 + r_clump * ratio2 * ratio2) * f_grad


@nb.njit(cache=True, inline="always")
def shift_result(sx_sum, sy_sum, coef_d, no_inward, wnx, wny, near_in, near_out, cap, taylor, m00, m01, m11, grx, gry,
                 gux, guy, gvx, gvy):
    """(delta x, delta y, delta rho, delta u, delta v) of one particle from its sums (``delta_plus_shift_row``):
    delta r = -D sum, less its component into the nearest wall with ``no_inward`` (normal (wnx, wny) into the
    fluid), less an upstream part beside the inlet and a downstream part beside the outlet, capped at ``cap``;
    with ``taylor`` the first-order change of rho and u along it from the renormalised gradients.  Shared by both
    engines' walks."""
    dx = -coef_d * sx_sum
    dy = -coef_d * sy_sum
    if no_inward:
        into = dx * wnx + dy * wny
        if into < 0.0:
            dx -= into * wnx
            dy -= into * wny
    if near_in and dx < 0.0:
        dx = 0.0
    if near_out and dx > 0.0:
        dx = 0.0
    size = math.sqrt(dx * dx + dy * dy)
    if size > cap:
        dx *= cap / size
        dy *= cap / size
    if not taylor:
        return dx, dy, 0.0, 0.0, 0.0
    # M^-1 applied to each gradient sum; a support too thin to invert (det <= 0.01 of a full one's 1) keeps
    # the plain sums, as the renormalised delta-SPH term does
    det = m00 * m11 - m01 * m01
    if det > 1e-2:
        i00 = m11 / det
        i01 = -m01 / det
        i10 = i01
        i11 = m00 / det
    else:
        i00 = 1.0
        i01 = 0.0
        i10 = 0.0
        i11 = 1.0
    # M_ij = sum V (x_b - x_a)_i (grad W)_j, so grad phi = M^-T g: component j = sum_i (M^-1)_ij g_i
    d_rho = dx * (i00 * grx + i10 * gry) + dy * (i01 * grx + i11 * gry)
    d_u = dx * (i00 * gux + i10 * guy) + dy * (i01 * gux + i11 * guy)
    d_v = dx * (i00 * gvx + i10 * gvy) + dy * (i01 * gvx + i11 * gvy)
    return dx, dy, d_rho, d_u, d_v


_delta_plus_shift_row_cpu = nb.njit(cache=True, error_model="numpy")(delta_plus_shift_row)


@nb.njit(cache=True, parallel=True)
def delta_plus_shift_by_rows(fields, skind, wall, cell_start, cell_sorted, ncell, reach, periodic, box_len,
                             kernel_code, h, support, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift,
                             out_drho, out_dvel):
    """``delta_plus_shift_row`` for every particle on the CPU, one call per particle as the CUDA engine runs it: the
    reference that the numba engine's faster walk (sphstudy.solver.numba.shift_pass.delta_plus_shift) is tested
    against."""
    for a in nb.prange(fields.shape[0]):
        _delta_plus_shift_row_cpu(a, fields, skind, wall, cell_start, cell_sorted, ncell[0], ncell[1], reach,
                                  periodic[0], periodic[1], box_len[0], box_len[1], kernel_code, h, support, order,
                                  coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift, out_drho, out_dvel)
