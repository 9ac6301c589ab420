"""The CUDA backend's per-row kernels: time integration, the right-hand side's assembly, the reductions that
give the step its scalars (dt, the force on the body, the diagnostics), the probes and the open-boundary
buffers (numba-cuda kernels, one thread per particle row; sphstudy.solver.cuda.backend).

Each is the device form of a CPU function and names it; the buffer kernels call the same scalar inflow
profile and inverse EOS (sphstudy.solver.boundaries, sphstudy.solver.walls).  Reductions add within a block in
shared memory and then once per block into the result, so a million rows cost a few thousand global atomics.
"""
from __future__ import annotations

import math

from numba import cuda, float64

from ..boundaries import characteristic_row, inflow_factor, inflow_row
from ..integrator import wrapped
from ..kernels import SIGMA, shape
from ..physics import pressure

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4


@cuda.jit
def verlet_kernel(pos, vel, rho, vel_prev, rho_prev, acc, drho, kind, n, dt, euler, lo_x, lo_y, lx, ly, per_x,
                  per_y):
    """Modified Verlet (Monaghan 1994) of one row: sphstudy.solver.integrator.verlet_update."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        k = kind[i]
        if k == DEAD:
            continue
        for d in range(2):
            if k == FLUID:
                v = vel[i, d]
                pos[i, d] += dt * v + 0.5 * dt * dt * acc[i, d]
                if euler:
                    vel[i, d] = v + dt * acc[i, d]
                else:
                    vel[i, d] = vel_prev[i, d] + 2.0 * dt * acc[i, d]
                vel_prev[i, d] = v
            else:
                pos[i, d] += dt * vel[i, d]
                vel_prev[i, d] = vel[i, d]
        if k == FLUID or k == BOUNDARY:
            r = rho[i]
            if euler:
                rho[i] = r + dt * drho[i]
            else:
                rho[i] = rho_prev[i] + 2.0 * dt * drho[i]
            rho_prev[i] = r
        else:
            rho_prev[i] = rho[i]
        pos[i, 0] = wrapped(pos[i, 0], lo_x, lx, per_x)
        pos[i, 1] = wrapped(pos[i, 1], lo_y, ly, per_y)


@cuda.jit
def kick_kernel(vel, acc, kind, n, half_dt):
    """A half kick of kick-drift-kick: sphstudy.solver.integrator.kdk_kick."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID:
            vel[i, 0] += half_dt * acc[i, 0]
            vel[i, 1] += half_dt * acc[i, 1]


@cuda.jit
def drift_kernel(pos, vel, kind, n, dt, lo_x, lo_y, lx, ly, per_x, per_y):
    """The drift of kick-drift-kick: sphstudy.solver.integrator.kdk_drift."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] != DEAD:
            pos[i, 0] = wrapped(pos[i, 0] + dt * vel[i, 0], lo_x, lx, per_x)
            pos[i, 1] = wrapped(pos[i, 1] + dt * vel[i, 1], lo_y, ly, per_y)


@cuda.jit
def density_kernel(rho, drho, kind, n, dt):
    """The density update of kick-drift-kick: sphstudy.solver.integrator.kdk_density."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID or kind[i] == BOUNDARY:
            rho[i] += dt * drho[i]


@cuda.jit
def copy1(src, dst, n):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        dst[i] = src[i]


@cuda.jit
def copy2(src, dst, n):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        dst[i, 0] = src[i, 0]
        dst[i, 1] = src[i, 1]


@cuda.jit
def assemble_rhs(acc_p, acc_v, acc, drho, rho, rho_prev, kind, n, wall_from_fluid, accel_x, accel_y):
    """acc = acc_p + acc_v (+ the body force on FLUID rows); where the wall density comes from the fluid
    (wall=adami, body_density=fluid_average), Eq. (1) must not move it: the end of Solver.compute_rhs."""
    for i in range(cuda.grid(1), acc.shape[0], cuda.gridsize(1)):
        acc[i, 0] = acc_p[i, 0] + acc_v[i, 0]
        acc[i, 1] = acc_p[i, 1] + acc_v[i, 1]
        if i >= n:
            continue
        k = kind[i]
        if wall_from_fluid and k == BOUNDARY:
            drho[i] = 0.0
            rho_prev[i] = rho[i]
        if k == FLUID:
            acc[i, 0] += accel_x
            acc[i, 1] += accel_y


@cuda.jit
def zero_wall_drho(drho, kind, n):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == BOUNDARY:
            drho[i] = 0.0


@cuda.jit
def filter_history(rho, before, rho_prev, kind, n):
    """rho_prev += rho_filtered - rho on FLUID rows (Solver.filter_density: the Verlet history moves with it)."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID:
            rho_prev[i] += rho[i] - before[i]


@cuda.jit
def fluid_max_norms(acc, vel, kind, n, out):
    """out[0] = max |a|, out[1] = max |u| over the FLUID rows (paper Eq. (16); the CFL signal speed):
    sphstudy.solver.integrator.max_fluid_norm.  ``out`` starts at zero."""
    part = cuda.shared.array(2, float64)
    if cuda.threadIdx.x == 0:
        part[0] = 0.0
        part[1] = 0.0
    cuda.syncthreads()
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID:
            cuda.atomic.max(part, 0, math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2))
            cuda.atomic.max(part, 1, math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2))
    cuda.syncthreads()
    if cuda.threadIdx.x == 0:
        cuda.atomic.max(out, 0, part[0])
        cuda.atomic.max(out, 1, part[1])


@cuda.jit
def body_sums_kernel(body, kind, mass, acc_p, acc_v, acc_uniform, n, out):
    """Sum over the body's particles of m a, pressure, viscous and rest-pressure parts (paper Section 2.4.1):
    sphstudy.solver.forces.body_force_sums.  ``out`` (6) starts at zero."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if body[i] and kind[i] == BOUNDARY:
            m = mass[i]
            cuda.atomic.add(out, 0, m * acc_p[i, 0])
            cuda.atomic.add(out, 1, m * acc_p[i, 1])
            cuda.atomic.add(out, 2, m * acc_v[i, 0])
            cuda.atomic.add(out, 3, m * acc_v[i, 1])
            cuda.atomic.add(out, 4, m * acc_uniform[i, 0])
            cuda.atomic.add(out, 5, m * acc_uniform[i, 1])


@cuda.jit
def diagnostics_kernel(pos, vel, rho, mass, kind, min_r2, n, rho0, cx, cy, clump_r2, out):
    """Over the FLUID rows: out = (max |rho - rho0|, sum m |u|^2 / 2, count, min distance to (cx, cy),
    min of min_r2, count of min_r2 < clump_r2).  ``out`` starts at (0, 0, 0, inf, inf, 0)."""
    part = cuda.shared.array(6, float64)
    t = cuda.threadIdx.x
    if t < 6:
        part[t] = math.inf if t == 3 or t == 4 else 0.0
    cuda.syncthreads()
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] != FLUID:
            continue
        cuda.atomic.max(part, 0, abs(rho[i] - rho0))
        cuda.atomic.add(part, 1, 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2))
        cuda.atomic.add(part, 2, 1.0)
        cuda.atomic.min(part, 3, math.sqrt((pos[i, 0] - cx) ** 2 + (pos[i, 1] - cy) ** 2))
        cuda.atomic.min(part, 4, min_r2[i])
        if min_r2[i] < clump_r2:
            cuda.atomic.add(part, 5, 1.0)
    cuda.syncthreads()
    if t == 0:
        cuda.atomic.max(out, 0, part[0])
        cuda.atomic.add(out, 1, part[1])
        cuda.atomic.add(out, 2, part[2])
        cuda.atomic.min(out, 3, part[3])
        cuda.atomic.min(out, 4, part[4])
        cuda.atomic.add(out, 5, part[5])


@cuda.jit
def probe_kernel(points, pos, vel, rho, mass, kind, n, kernel_code, h, support, eos_code, rho0, cs, p0, sums):
    """Shepard sums of the FLUID particles at each point, one block per point (sphstudy.solver.probes.shepard_probe):
    sums[k] = (sum W V, sum W V (P - P(rho0)), sum W V u, sum W V v), starting at zero."""
    k = cuda.blockIdx.x
    px = points[k, 0]
    py = points[k, 1]
    sigma = SIGMA[kernel_code, 1] / (h * h)
    support2 = support * support
    p_ref = pressure(eos_code, rho0, rho0, cs, p0)
    for i in range(cuda.threadIdx.x, n, cuda.blockDim.x):
        if kind[i] != FLUID:
            continue
        dx = px - pos[i, 0]
        dy = py - pos[i, 1]
        r2 = dx * dx + dy * dy
        if r2 >= support2:
            continue
        w = sigma * shape(kernel_code, math.sqrt(r2) / h)[0] * mass[i] / rho[i]
        cuda.atomic.add(sums, (k, 0), w)
        cuda.atomic.add(sums, (k, 1), w * (pressure(eos_code, rho[i], rho0, cs, p0) - p_ref))
        cuda.atomic.add(sums, (k, 2), w * vel[i, 0])
        cuda.atomic.add(sums, (k, 3), w * vel[i, 1])


@cuda.jit
def impose_inflow_kernel(vel, pos, kind, n, which_a, which_b, u, profile_code, y0, height):
    """(u f(y), 0) on the rows of kind ``which_a`` or ``which_b``: sphstudy.solver.boundaries.impose_profile."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if (kind[i] == which_a or kind[i] == which_b):
            vel[i, 0] = u * inflow_factor(profile_code, pos[i, 1], y0, height)
            vel[i, 1] = 0.0


_inflow_row = cuda.jit(device=True)(inflow_row)
_characteristic_row = cuda.jit(device=True)(characteristic_row)


@cuda.jit
def buffer_roles(pos, rho, rho_prev, mass, kind, n, x_in, x_out, x_end, rho_out, entered, totals):
    """The role changes of sphstudy.solver.boundaries.update_buffers: INFLOW past x_in becomes FLUID
    (``entered`` = 1, its replacement is made by buffer_append), FLUID past x_out becomes OUTFLOW, OUTFLOW past
    x_end DEAD.  totals += (mass in, mass out, removed)."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        entered[i] = 0
        k = kind[i]
        if k == INFLOW:
            if pos[i, 0] >= x_in:
                kind[i] = FLUID
                entered[i] = 1
                cuda.atomic.add(totals, 0, mass[i])
        elif k == FLUID:
            if pos[i, 0] >= x_out:
                kind[i] = OUTFLOW
                cuda.atomic.add(totals, 1, mass[i])
                if rho_out > 0.0:
                    rho[i] = rho_out
                    rho_prev[i] = rho_out
        elif k == OUTFLOW:
            if pos[i, 0] >= x_end:
                kind[i] = DEAD
                cuda.atomic.add(totals, 2, 1.0)


@cuda.jit
def buffer_append(pos, vel, rho, vel_prev, rho_prev, mass, kind, normal, depth, body, n, entered, slot,
                  buffer_width, u_in, rho_in, profile_code, y0, height, keep_volume):
    """A new INFLOW particle buffer_width upstream of each particle that entered, in row n + slot[i] (the
    exclusive prefix sum of ``entered``: the rows the CPU's serial loop gives), every field written; its mass
    the parent's, or with ``keep_volume`` the parent's volume at rho_in."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if entered[i] != 0:
            _inflow_row(i, n + slot[i], pos, vel, rho, vel_prev, rho_prev, mass, kind, normal, depth, body,
                        buffer_width, u_in, rho_in, profile_code, y0, height, keep_volume)


@cuda.jit(device=True)
def _characteristic_sums_one(i, pos, vel, rho, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0, cs, p0,
                             profile_code, sums):
    x = pos[i, 0]
    if x < x_in + strip:
        side = 0
    elif x >= x_out - strip:
        side = 1
    else:
        return
    nbins = sums.shape[0]
    bin_ = min(max(int((pos[i, 1] - y_lo) / width * nbins), 0), nbins - 1)
    r = rho[i]
    if r <= 0.0:
        return
    p = pressure(eos_code, r, rho0, cs, p0)
    if side == 0:
        cuda.atomic.add(sums, (bin_, 0), 1.0)
        cuda.atomic.add(sums, (bin_, 1), p)
    else:
        cuda.atomic.add(sums, (bin_, 2), 1.0)
        u = vel[i, 0]
        if profile_code != 0:
            u -= u_in * inflow_factor(profile_code, pos[i, 1], y_lo, width)
        cuda.atomic.add(sums, (bin_, 3), u)
        cuda.atomic.add(sums, (bin_, 4), vel[i, 1])
        cuda.atomic.add(sums, (bin_, 5), p)


@cuda.jit
def characteristic_sums_kernel(pos, vel, rho, kind, n, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0, cs,
                               p0, profile_code, sums):
    """The per-bin sums of the fluid strips beside the thresholds (the first pass of
    sphstudy.solver.boundaries.characteristic_state): sums[bin] += (count, p) at the inlet, (count, u or its
    departure from the profile, v, p) at the outlet."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID:
            _characteristic_sums_one(i, pos, vel, rho, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0, cs, p0,
                                     profile_code, sums)


@cuda.jit
def characteristic_apply_kernel(pos, vel, rho, kind, n, y_lo, width, u_in, eos_code, rho0, cs, p0, state,
                                profile_code, mass, keep_volume):
    """The buffer particles' velocity and density from the bins' state (the last pass of
    sphstudy.solver.boundaries.characteristic_state), their mass scaled with the density where
    ``keep_volume``."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        k = kind[i]
        if k == INFLOW or k == OUTFLOW:
            _characteristic_row(i, pos, vel, rho, kind, y_lo, width, u_in, eos_code, rho0, cs, p0, state,
                                profile_code, mass, keep_volume)
