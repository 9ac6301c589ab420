"""The CUDA backend's neighbour sums (numba-cuda kernels, one thread per cell-ordered particle).

Each kernel is the device form of a CPU function and calls the same scalar physics, compiled for the device from
the one source: the kernel shapes of paper Eqs. (10)-(13) (sphstudy.solver.kernels.shape, grad_factor), the
equations of state, Eqs. (3)-(5), and the viscous terms, Eqs. (6)-(9) (sphstudy.solver.physics), the inverse EOS
of the Adami wall (sphstudy.solver.walls), the periodic cell walk (sphstudy.solver.cells) and the pair loop's
cell rows (sphstudy.solver.neighbours.cell_row). A kernel written once serves both backends. Neighbours are
visited in the CPU's order: cell rows from bottom to top, and within a row the unwrapped range first, then the
part that wraps around a periodic x axis."""
from __future__ import annotations

import math

from numba import cuda

from ..cells import MASS, P_RHO2, RHO, VOL, VX, VY, X, Y
from ..filters import kernel_sum_density_row
from ..forces import uniform_pressure_row
from ..kernels import SIGMA, grad_factor, shape
from ..neighbours import cell_row
from ..physics import viscous_pair, wall_pair_velocity
from ..shifting import delta_plus_shift_row, shift_mean_row
from ..walls import adami_wall_row

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4

_cell_row = cuda.jit(device=True)(cell_row)


@cuda.jit(device=True)
def _pair_sums_one(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                   kernel_code, visc_code, h, support, mu, beta_max, wall_code, delta_hc, density_only,
                   grad_sorted, grad_out, renormalise, order, acc_p, acc_v, drho, min_r2):
    kind_a = skind[a]
    i = order[a]
    if kind_a == INFLOW or kind_a == OUTFLOW:
        drho[i] = 0.0
        if not density_only:
            acc_p[i, 0] = 0.0
            acc_p[i, 1] = 0.0
            acc_v[i, 0] = 0.0
            acc_v[i, 1] = 0.0
            min_r2[i] = math.inf
        return
    inv_h = 1.0 / h
    sigma = SIGMA[kernel_code, 1] / (h * h)
    norm_f = sigma * inv_h * inv_h
    support2 = support * support
    need_d2 = visc_code >= 2 and not density_only
    is_fluid_a = kind_a == FLUID
    xa = fields[a, X]
    ya = fields[a, Y]
    vxa = fields[a, VX]
    vya = fields[a, VY]
    rho_a = fields[a, RHO]
    pa_term = fields[a, P_RHO2]
    mu_over_rho_a = mu / rho_a
    gax = 0.0
    gay = 0.0
    if density_only:
        gax = grad_sorted[a, 0]
        gay = grad_sorted[a, 1]
    sum_div = 0.0
    sum_diff = 0.0
    apx = 0.0
    apy = 0.0
    avx = 0.0
    avy = 0.0
    r2min = math.inf
    m00 = 0.0
    m01 = 0.0
    m11 = 0.0
    g0 = 0.0
    g1 = 0.0
    c = cell_sorted[a]
    ccy = c // nx
    ccx = c - ccy * nx
    for oy in range(-reach, reach + 1):
        usable, lo1, hi1, wrap, lo2, hi2, sh2, shift_y = _cell_row(ccx, ccy, oy, nx, ny, reach, per_x, per_y, lx, ly,
                                                                 cell_start)
        if not usable:
            continue
        for seg in range(2):
            if seg == 0:
                b_lo = lo1
                b_hi = hi1
                shx = 0.0
            else:
                if not wrap:
                    continue
                b_lo = lo2
                b_hi = hi2
                shx = sh2
            for b in range(b_lo, b_hi):
                rx = xa - (fields[b, X] + shx)
                ry = ya - (fields[b, Y] + shift_y)
                r2 = rx * rx + ry * ry
                kind_b = skind[b]
                if r2 >= support2 or r2 == 0.0 or (not is_fluid_a and kind_b != FLUID):
                    continue
                q = math.sqrt(r2) * inv_h
                f_grad = norm_f * grad_factor(kernel_code, q)
                vol_b = fields[b, VOL]
                if density_only:
                    sum_div += vol_b * f_grad * ((vxa - fields[b, VX]) * rx + (vya - fields[b, VY]) * ry)
                    if is_fluid_a and kind_b != BOUNDARY:
                        d_rho = fields[b, RHO] - rho_a
                        sum_diff += vol_b * (d_rho + 0.5 * ((gax + grad_sorted[b, 0]) * rx
                                                            + (gay + grad_sorted[b, 1]) * ry)) * f_grad
                        if renormalise:
                            cw = vol_b * f_grad
                            m00 -= cw * rx * rx
                            m01 -= cw * rx * ry
                            m11 -= cw * ry * ry
                            g0 += cw * d_rho * rx
                            g1 += cw * d_rho * ry
                    continue
                d2w = norm_f * shape(kernel_code, q)[2] if need_d2 else 0.0
                gx = f_grad * rx
                gy = f_grad * ry
                m_b = fields[b, MASS]
                vx = vxa - fields[b, VX]
                vy = vya - fields[b, VY]
                sum_div += vol_b * (vx * gx + vy * gy)
                pcoef = m_b * (pa_term + fields[b, P_RHO2])
                apx -= pcoef * gx
                apy -= pcoef * gy
                if kind_b == BOUNDARY or not is_fluid_a:
                    # one call a side: the device code types a row index chosen between a and b poorly
                    if is_fluid_a:
                        vx, vy = wall_pair_velocity(wall_code, beta_max, True, wall[b, 0], wall[b, 1], wall[b, 2], vx,
                                                    vy, rx, ry, vxa, vya)
                    else:
                        vx, vy = wall_pair_velocity(wall_code, beta_max, False, wall[a, 0], wall[a, 1], wall[a, 2], vx,
                                                    vy, rx, ry, fields[b, VX], fields[b, VY])
                else:
                    sum_diff += vol_b * (fields[b, RHO] - rho_a) * f_grad
                    if kind_b == FLUID and r2 < r2min:
                        r2min = r2
                dvx, dvy = viscous_pair(visc_code, 2, m_b, vol_b, rho_a, fields[b, RHO], mu, mu_over_rho_a,
                                        vx, vy, rx, ry, r2, f_grad, d2w)
                avx += dvx
                avy += dvy
    if density_only and renormalise and is_fluid_a:
        det = m00 * m11 - m01 * m01
        if det > 1e-2:
            grad_out[i, 0] = (m11 * g0 - m01 * g1) / det
            grad_out[i, 1] = (m00 * g1 - m01 * g0) / det
        else:
            grad_out[i, 0] = g0
            grad_out[i, 1] = g1
    drho[i] = rho_a * sum_div - 2.0 * delta_hc * sum_diff
    if not density_only:
        acc_p[i, 0] = apx
        acc_p[i, 1] = apy
        acc_v[i, 0] = avx
        acc_v[i, 1] = avy
        min_r2[i] = r2min


@cuda.jit
def pair_sums_kernel(fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                     kernel_code, visc_code, h, support, mu, beta_max, wall_code, delta_hc, density_only,
                     grad_sorted, grad_out, renormalise, order, acc_p, acc_v, drho, min_r2):
    """Continuity, paper Eq. (1), and momentum, paper Eq. (2), of one particle: the device form of
    sphstudy.solver.numba.step.pair_sums (its docstring gives the wall, delta-SPH and density-only rules), with the
    same outputs in particle order."""
    for a in range(cuda.grid(1), cell_start[nx * ny], cuda.gridsize(1)):
        _pair_sums_one(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                       kernel_code, visc_code, h, support, mu, beta_max, wall_code, delta_hc, density_only,
                       grad_sorted, grad_out, renormalise, order, acc_p, acc_v, drho, min_r2)


_adami_wall_one = cuda.jit(device=True)(adami_wall_row)



@cuda.jit
def adami_wall_kernel(fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code, h,
                      support, eos_code, rho0, cs, p0, accel_x, accel_y, order, rho_out):
    """The wall state of Adami, Hu & Adams (2012), Eqs. (22), (23), (27), (28), of one BOUNDARY particle: the
    device form of sphstudy.solver.walls.adami_wall_state."""
    for a in range(cuda.grid(1), cell_start[nx * ny], cuda.gridsize(1)):
        _adami_wall_one(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                        kernel_code, h, support, eos_code, rho0, cs, p0, accel_x, accel_y, order, rho_out)


_kernel_sum_density_one = cuda.jit(device=True)(kernel_sum_density_row)



@cuda.jit
def kernel_sum_density_kernel(fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code,
                              h, support, order, rho_out, normalise, target_kind, source_kind):
    """The kernel-sum density of one ``target_kind`` particle (Monaghan 1992; Shepard-normalised with
    ``normalise``, Colagrossi & Landrini 2003): the device form of
    sphstudy.solver.numba.density_pass.kernel_sum_density."""
    for a in range(cuda.grid(1), cell_start[nx * ny], cuda.gridsize(1)):
        _kernel_sum_density_one(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                                kernel_code, h, support, order, rho_out, normalise, target_kind, source_kind)


_uniform_pressure_one = cuda.jit(device=True)(uniform_pressure_row)



@cuda.jit
def uniform_pressure_kernel(fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code, h,
                            support, order, p_rest, acc_out):
    """The rest pressure's part of a BOUNDARY particle's pressure acceleration, paper Eq. (2) with P = p_rest:
    the device form of sphstudy.solver.forces.uniform_pressure_accel."""
    for a in range(cuda.grid(1), cell_start[nx * ny], cuda.gridsize(1)):
        _uniform_pressure_one(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                              kernel_code, h, support, order, p_rest, acc_out)



_delta_plus_shift_one = cuda.jit(device=True)(delta_plus_shift_row)


@cuda.jit
def delta_plus_shift_kernel(fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                            kernel_code, h, support, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift,
                            out_drho, out_dvel):
    """The delta+-SPH shift of one FLUID particle (Sun et al. 2017): the device form of
    sphstudy.solver.numba.shift_pass.delta_plus_shift."""
    for a in range(cuda.grid(1), cell_start[nx * ny], cuda.gridsize(1)):
        _delta_plus_shift_one(a, fields, skind, wall, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly,
                              kernel_code, h, support, order, coef_d, r_clump, rho0, cap, taylor, wall_rule, out_shift,
                              out_drho, out_dvel)


_shift_mean_one = cuda.jit(device=True)(shift_mean_row)


@cuda.jit
def shift_mean_kernel(fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code, h,
                      support, order, shift, out_mean, out_beside):
    """The Shepard average of the shift around one FLUID particle (numerics.shift_mean=removed): the device form of
    sphstudy.solver.numba.shift_pass.kept_mean."""
    for a in range(cuda.grid(1), cell_start[nx * ny], cuda.gridsize(1)):
        _shift_mean_one(a, fields, skind, cell_start, cell_sorted, nx, ny, reach, per_x, per_y, lx, ly, kernel_code,
                        h, support, order, shift, out_mean, out_beside)
