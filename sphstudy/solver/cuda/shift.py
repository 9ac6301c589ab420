"""The CUDA backend's particle shift and force diagnostic: ``regularisation=shift`` at the end of the drift (the
device form of sphstudy.solver.numba.core.Solver.regularise, from the row function the CPU compiles too,
sphstudy.solver.shifting.delta_plus_shift_row) and the circle integral of the force on the host
(sphstudy.solver.probes.ring_force)."""
from __future__ import annotations

from numba import cuda

from ..integrator import wrapped
from ..probes import linear_probe
from ..probes import ring_force as ring_force_host
from ..shifting import R_CLUMP, SHIFT_WALL_RULES, remove_shift_mean_row
from .cells import THREADS, blocks
from .sph import delta_plus_shift_kernel, shift_mean_kernel
from .update import fluid_max_norms

FLUID = 0
#: the shift's per-particle rows of a CudaBackend (its ROWS), not checkpointed: name -> trailing shape
SCRATCH = {"shift": (2,), "shift_drho": (), "shift_dvel": (2,), "shift_mean": (2,), "shift_beside": ()}
_remove_shift_mean_one = cuda.jit(device=True)(remove_shift_mean_row)


@cuda.jit
def remove_shift_mean_kernel(shift, mean, beside, kind, n, cap):
    """The FLUID rows' shift less its Shepard average (sphstudy.solver.shifting.remove_shift_mean)."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID:
            _remove_shift_mean_one(i, shift, mean, beside, cap)


@cuda.jit
def apply_shift_kernel(pos, rho, vel, rho_prev, vel_prev, kind, n, shift, shift_drho, shift_dvel, taylor, history,
                       lo_x, lo_y, lx, ly, per_x, per_y):
    """The FLUID rows moved by the shift, their density and velocity corrected along it with ``taylor`` (and the
    Verlet history with ``history``): Solver.regularise with sphstudy.solver.shifting.apply_shift."""
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if kind[i] == FLUID:
            pos[i, 0] = wrapped(pos[i, 0] + shift[i, 0], lo_x, lx, per_x)
            pos[i, 1] = wrapped(pos[i, 1] + shift[i, 1], lo_y, ly, per_y)
            if taylor:
                rho[i] += shift_drho[i]
                vel[i, 0] += shift_dvel[i, 0]
                vel[i, 1] += shift_dvel[i, 1]
                if history:
                    rho_prev[i] += shift_drho[i]
                    vel_prev[i, 0] += shift_dvel[i, 0]
                    vel_prev[i, 1] += shift_dvel[i, 1]


def regularise(backend, history: bool = False) -> None:
    """The delta+-SPH shift of a CudaBackend's FLUID rows, D = shift_coef h |u|max dt, and with
    shift_correction=taylor their density and velocity (and with ``history`` the Verlet history) carried along it."""
    s, d, n = backend.settings, backend.d, backend.n
    if s.regularisation != "shift":
        return
    grid = (blocks(n), THREADS)
    norms = backend._zero("norms")
    fluid_max_norms[grid](d.acc, d.vel, d.kind, n, norms)
    umax = float(backend._to_host(norms)[1])
    backend._build_cells()
    c = backend.cells
    taylor = s.shift_correction == "taylor"
    delta_plus_shift_kernel[grid](c.fields, c.skind, c.wall, c.cell_start, c.cell_sorted, *backend._grid_args(),
                                  backend.codes[0], s.h, s.support, c.order, s.shift_coef * s.h * umax * backend.dt,
                                  R_CLUMP, s.rho0, s.shift_cap * s.h, taylor, SHIFT_WALL_RULES.index(s.shift_wall),
                                  d.shift, d.shift_drho, d.shift_dvel)
    if s.shift_mean == "removed":
        shift_mean_kernel[grid](c.fields, c.skind, c.cell_start, c.cell_sorted, *backend._grid_args(), backend.codes[0],
                                s.h, s.support, c.order, d.shift, d.shift_mean, d.shift_beside)
        remove_shift_mean_kernel[grid](d.shift, d.shift_mean, d.shift_beside, d.kind, n, s.shift_cap * s.h)
    lo_x, lo_y, lx, ly, per_x, per_y = backend.geometry
    apply_shift_kernel[grid](d.pos, d.rho, d.vel, d.rho_prev, d.vel_prev, d.kind, n, d.shift, d.shift_drho,
                             d.shift_dvel, taylor, history, lo_x, lo_y, lx, ly, per_x, per_y)


def ring_force(backend, center, radius: float, spacing: float) -> tuple:
    """The circle integral of the flow's traction (sphstudy.solver.probes.ring_force) on a copy of the rows."""
    rows, s = backend._host_rows(("pos", "vel", "rho", "mass", "kind")), backend.settings
    return ring_force_host(center, radius, spacing, rows["pos"], rows["vel"], rows["rho"], rows["mass"], rows["kind"],
                           backend.n, backend.codes[0], s.h, s.support, backend.codes[2], s.rho0, s.cs, s.p0, s.mu)


def linear_probe_values(backend, points):
    """Gauge pressure and velocity at the points from the linear moving-least-squares fit (sphstudy.solver.probes.
    linear_probe) on a copy of the rows."""
    rows, s = backend._host_rows(("pos", "vel", "rho", "mass", "kind")), backend.settings
    return linear_probe(points, rows["pos"], rows["vel"], rows["rho"], rows["mass"], rows["kind"], backend.n,
                        backend.codes[0], s.h, s.support, backend.codes[2], s.rho0, s.cs, s.p0)
