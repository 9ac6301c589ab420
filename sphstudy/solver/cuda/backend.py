"""``backend=cuda``: the whole step on the GPU with numba-cuda, behind sphstudy.solver.backend.Backend.

The particle arrays live on the device from the start of a run to its end.  A step is the CPU backend's sequence
(sphstudy.solver.numba.core.Solver.step, less what CUDA_REFUSES names) as kernel launches: the cell list by sort and
the gather (sphstudy.solver.cuda.cells), the neighbour sums (sphstudy.solver.cuda.sph), the updates, reductions and
buffers (sphstudy.solver.cuda.update), the shift (sphstudy.solver.cuda.shift).  Per step only scalars cross to the
host: |a|max and |u|max for dt, the six force sums on the body, the buffers' counts and the few numbers of the
characteristic bins.  The arrays cross only for snapshots, checkpoints (in the CPU backend's layout, so a run
checkpointed by one backend resumes on the other) and the force's circle integral.  Under ``NUMBA_ENABLE_CUDASIM=1``
the same kernels run in numba's CUDA simulator on the CPU, which is how the test suite checks this backend against
the numba one on a machine without a GPU.
"""
from __future__ import annotations

import math
import time

import numpy as np
from numba import cuda

from ...registry import CUDA_REFUSES, DEAD, EOS, FLUID, KERNELS, VISCOSITIES, WALLS
from ..boundaries import characteristic_update
from ..cells import CELL_REACH, cell_grid
from ..integrator import time_step
from ..particles import Box, Particles
from ..physics import pressure
from ..settings import SolverSettings, solver_settings
from . import shift as cuda_shift
from .cells import (
    THREADS,
    CellList,
    Scan,
    blocks,
    fill_rows1,
    fill_rows2,
    gather_rows2,
    keep_flags,
    scatter_kept1,
    scatter_kept2,
)
from .sph import adami_wall_kernel, kernel_sum_density_kernel, pair_sums_kernel, uniform_pressure_kernel
from .update import (
    assemble_rhs,
    body_sums_kernel,
    buffer_append,
    buffer_roles,
    characteristic_apply_kernel,
    characteristic_sums_kernel,
    copy1,
    copy2,
    density_kernel,
    diagnostics_kernel,
    drift_kernel,
    filter_history,
    fluid_max_norms,
    impose_inflow_kernel,
    kick_kernel,
    probe_kernel,
    verlet_kernel,
    zero_wall_drho,
)

BOUNDARY = 1
#: numerics.precision: the storage of the floating-point particle arrays on the device
PRECISION = {"float64": np.float64, "float32": np.float32}
FIELDS = tuple(name for name in Particles.FIELDS if name != "h")  # the device runs one smoothing length
#: every per-particle array on the device, with the value of an unused row: FIELDS, then Solver.PER_PARTICLE's
ROWS = {"pos": 0.0, "vel": 0.0, "rho": 0.0, "mass": 0.0, "kind": DEAD, "normal": 0.0, "depth": 0.0, "body": False,
        "vel_prev": 0.0, "rho_prev": 0.0, "acc_p": 0.0, "acc_v": 0.0, "acc": 0.0, "drho": 0.0, "min_r2": math.inf,
        "acc_uniform": 0.0, "grad_rho": 0.0, **{name: 0.0 for name in cuda_shift.SCRATCH}}
SOLVER_STATE = ("vel_prev", "rho_prev", "acc_p", "acc_v", "acc", "drho", "min_r2", "acc_uniform", "grad_rho")


def unsupported(settings: dict) -> tuple[str, object] | None:
    """The first (setting, value) of ``settings`` that backend=cuda cannot run, or None."""
    for key, values in CUDA_REFUSES.items():
        if settings.get(key) in values:
            return key, settings[key]
    return None


def available() -> bool:
    """True where numba-cuda finds a GPU (or runs its simulator, NUMBA_ENABLE_CUDASIM=1)."""
    try:
        return bool(cuda.is_available())
    except Exception:  # noqa: BLE001 - a missing driver raises from deep inside the bindings
        return False


def require_device() -> None:
    """Raise RuntimeError, saying what backend=cuda needs, where numba-cuda finds no GPU."""
    if not available():
        raise RuntimeError("backend=cuda finds no CUDA GPU here (numba-cuda: cuda.is_available() is False); "
                           "install sphstudy[cuda] on a machine with an NVIDIA GPU and driver, or set "
                           "NUMBA_ENABLE_CUDASIM=1 to run the kernels in numba's CUDA simulator (slow)")


def _fill(array, start: int, stop: int, value) -> None:
    if stop > start:
        kernel = fill_rows1 if array.ndim == 1 else fill_rows2
        kernel[blocks(stop - start), THREADS](array, start, stop, value)


class _Rows:
    """The per-particle device arrays (ROWS), ``capacity`` rows each; floating-point fields in ``real``."""

    def __init__(self, host: dict, capacity: int, real):
        for name, fill in ROWS.items():
            src = host[name] if name in host else np.zeros((0,) + cuda_shift.SCRATCH[name])
            dtype = real if src.dtype.kind == "f" else src.dtype
            arr = np.full((capacity,) + src.shape[1:], fill, dtype=dtype)
            arr[: len(src)] = src
            setattr(self, name, cuda.to_device(arr))


class CudaBackend:
    """The GPU engine (numba-cuda): the CPU backend's step, every array resident on the device."""

    name = "cuda"

    def __init__(self, settings: SolverSettings, box: Box, particles: Particles, precision: str = "float64"):
        if precision not in PRECISION:
            raise ValueError(f"precision={precision!r} is not known; allowed: {', '.join(PRECISION)}")
        self.real = PRECISION[precision]
        bad = unsupported(vars(settings))
        if bad:
            raise ValueError(f"{bad[0]}={bad[1]!r} is not available with backend=cuda; use the numba backend")
        require_device()
        s = self.settings = settings
        self.codes = (KERNELS.code(s.kernel), VISCOSITIES.code(s.viscosity), EOS.code(s.eos))
        self.wall_code, self.kdk = WALLS.code(s.wall), s.integrator == "kdk"
        self.delta_hc = s.delta_coef * s.h * s.cs if s.density == "delta" else 0.0
        self.antuono = s.density == "delta" and s.delta_form == "antuono" and self.kdk
        self.filtering = s.density == "paper" and s.density_filter != "none"
        self.wall_from_fluid = self.wall_code == 1 or s.body_density == "fluid_average"
        self.body_accel = np.asarray(s.body_accel, dtype=float).copy()
        self.p_rest = pressure(self.codes[2], s.rho0, s.rho0, s.cs, s.p0)
        lo, length = np.asarray(box.lo, dtype=float), np.asarray(box.length, dtype=float)
        periodic = np.asarray(box.periodic, dtype=np.bool_)
        ncell = cell_grid(length, periodic, s.support)
        self.geometry = (float(lo[0]), float(lo[1]), float(length[0]), float(length[1]), bool(periodic[0]),
                         bool(periodic[1]))
        self.ncell, self.cell_size = (int(ncell[0]), int(ncell[1])), length / ncell
        self.n = particles.n
        cap = particles.pos.shape[0]
        host = {name: getattr(particles, name) for name in FIELDS}
        host.update(vel_prev=particles.vel.copy(), rho_prev=particles.rho.copy(), acc_p=np.zeros((cap, 2)),
                    acc_v=np.zeros((cap, 2)), acc=np.zeros((cap, 2)), drho=np.zeros(cap), min_r2=np.full(cap, np.inf),
                    acc_uniform=np.zeros((cap, 2)), grad_rho=np.zeros((cap, 2)))
        self._allocate(host, cap)
        self._small = {"norms": cuda.device_array(2), "body": cuda.device_array(6), "diag": cuda.device_array(6),
                       "totals": cuda.device_array(3)}
        self._dead = int(np.count_nonzero(particles.kind[: self.n] == DEAD))
        self.rhs_current = False
        self.time = 0.0
        self.steps = 0
        self.dt = 0.0
        self.dt_criterion = ""
        self.transfer_seconds = 0.0  # host-device copies of the step's scalars and of the boundary bins

    def _allocate(self, host: dict, cap: int) -> None:
        self.capacity = int(cap)
        self.d = _Rows(host, cap, self.real)
        self.cells = CellList(cap, self.ncell, self.geometry[:2], self.cell_size, self.real)
        self.row_scan = Scan(cap)
        self.rho_tmp = cuda.device_array(cap, dtype=self.real)
        self.vel_tmp = cuda.device_array((cap, 2), dtype=self.real)
        self.grad_sorted = cuda.to_device(np.zeros((cap, 2), dtype=self.real))
        self.flags = cuda.device_array(cap, dtype=np.int64)
        self.index = cuda.device_array(cap + 1, dtype=np.int64)

    def _to_host(self, array) -> np.ndarray:
        t0 = time.perf_counter()
        out = array.copy_to_host()
        self.transfer_seconds += time.perf_counter() - t0
        return out

    def _zero(self, key: str, values=None) -> object:
        arr = self._small[key]
        arr.copy_to_device(np.zeros(arr.shape) if values is None else np.asarray(values, dtype=float))
        return arr

    # -- the step ----------------------------------------------------------------------------------
    def _pair_args(self):
        c, s = self.cells, self.settings
        lo_x, lo_y, lx, ly, per_x, per_y = self.geometry
        return (c.fields, c.skind, c.wall, c.cell_start, c.cell_sorted, c.nx, c.ny, CELL_REACH, per_x, per_y, lx, ly,
                self.codes[0], self.codes[1], s.h, s.support, s.mu, s.beta_max, self.wall_code, self.delta_hc)

    def _walk_args(self):
        c = self.cells
        return (c.fields, c.skind, c.cell_start, c.cell_sorted, *self._grid_args(), self.codes[0], self.settings.h,
                self.settings.support, c.order)

    def _grid_args(self):
        lo_x, lo_y, lx, ly, per_x, per_y = self.geometry
        return self.cells.nx, self.cells.ny, CELL_REACH, per_x, per_y, lx, ly

    def _build_cells(self) -> None:
        s = self.settings
        self.cells.build(self.d, self.n, self.codes[2], s.rho0, s.cs, s.p0)

    def compute_rhs(self) -> None:
        """Eqs. (1)-(2) at the current state (sphstudy.solver.numba.core.Solver.compute_rhs)."""
        s, d, c, n = self.settings, self.d, self.cells, self.n
        grid = (blocks(n), THREADS)
        self._build_cells()
        if self.wall_code == 1:
            adami_wall_kernel[grid](c.fields, c.skind, c.wall, c.cell_start, c.cell_sorted, *self._grid_args(),
                                    self.codes[0], s.h, s.support, self.codes[2],
                                    s.rho0, s.cs, s.p0, float(self.body_accel[0]), float(self.body_accel[1]),
                                    c.order, d.rho)
        pair_sums_kernel[grid](*self._pair_args(), False, self.grad_sorted, d.grad_rho, False, c.order, d.acc_p,
                               d.acc_v, d.drho, d.min_r2)
        uniform_pressure_kernel[grid](*self._walk_args(), self.p_rest, d.acc_uniform)
        if self.wall_code == 0 and s.body_density == "fluid_average":
            kernel_sum_density_kernel[grid](*self._walk_args(), d.rho, True, BOUNDARY, FLUID)
        assemble_rhs[blocks(self.capacity), THREADS](d.acc_p, d.acc_v, d.acc, d.drho, d.rho, d.rho_prev, d.kind, n,
                                                     self.wall_from_fluid, float(self.body_accel[0]),
                                                     float(self.body_accel[1]))
        self.rhs_current = True

    def continuity(self) -> None:
        """d rho / dt alone at the current state (Solver.continuity)."""
        d, c, n, grid = self.d, self.cells, self.n, (blocks(self.n), THREADS)
        self._build_cells()
        if self.antuono:
            gather_rows2[grid](d.grad_rho, c.order, c.cell_start, c.ncells, self.grad_sorted)
        pair_sums_kernel[grid](*self._pair_args(), True, self.grad_sorted, d.grad_rho, self.antuono, c.order, d.acc_p,
                               d.acc_v, d.drho, d.min_r2)
        if self.wall_from_fluid:
            zero_wall_drho[grid](d.drho, d.kind, n)

    def choose_dt(self) -> None:
        """dt from paper Eqs. (14)-(16) (Solver.choose_dt), from the two maxima reduced on the device."""
        s = self.settings
        if s.dt_fixed > 0:
            self.dt, self.dt_criterion = s.dt_fixed, "fixed"
            return
        norms = self._zero("norms")
        fluid_max_norms[blocks(self.n), THREADS](self.d.acc, self.d.vel, self.d.kind, self.n, norms)
        amax, umax = self._to_host(norms)
        signal = s.cs + (umax if self.kdk else 0.0)
        self.dt, self.dt_criterion = time_step(s.h, signal, s.nu, amax, s.c_cfl, s.c_visc, s.c_force)

    def step(self) -> None:
        """One step, as Solver.step: modified Verlet with an Euler step every euler_period, or kick-drift-kick."""
        d, n = self.d, self.n
        grid = (blocks(n), THREADS)
        lo_x, lo_y, lx, ly, per_x, per_y = self.geometry
        if self.kdk:
            if not self.rhs_current:
                self.compute_rhs()
            self.choose_dt()
            half = 0.5 * self.dt
            kick_kernel[grid](d.vel, d.acc, d.kind, n, half)
            drift_kernel[grid](d.pos, d.vel, d.kind, n, half, lo_x, lo_y, lx, ly, per_x, per_y)
            copy1[grid](d.rho, self.rho_tmp, n)
            density_kernel[grid](d.rho, d.drho, d.kind, n, half)
            self.continuity()
            copy1[grid](self.rho_tmp, d.rho, n)
            density_kernel[grid](d.rho, d.drho, d.kind, n, self.dt)
            drift_kernel[grid](d.pos, d.vel, d.kind, n, half, lo_x, lo_y, lx, ly, per_x, per_y)
            self.regularise()
            copy2[grid](d.vel, self.vel_tmp, n)
            kick_kernel[grid](d.vel, d.acc, d.kind, n, half)
            self.compute_rhs()
            copy2[grid](self.vel_tmp, d.vel, n)
            kick_kernel[grid](d.vel, d.acc, d.kind, n, half)
        else:
            self.compute_rhs()
            self.choose_dt()
            euler = self.steps % self.settings.euler_period == 0
            verlet_kernel[grid](d.pos, d.vel, d.rho, d.vel_prev, d.rho_prev, d.acc, d.drho, d.kind, n, self.dt, euler,
                                lo_x, lo_y, lx, ly, per_x, per_y)
            self.regularise(history=True)
            self.rhs_current = False
        self.time += self.dt
        self.steps += 1
        if self.filtering and self.steps % self.settings.density_filter_period == 0:
            self.filter_density()

    regularise = cuda_shift.regularise  # regularisation=shift at the end of the drift (Solver.regularise)

    def filter_density(self) -> None:
        """The kernel-sum density of the FLUID rows, the Verlet history moved with it (Solver.filter_density)."""
        d, n = self.d, self.n
        grid = (blocks(n), THREADS)
        self._build_cells()
        copy1[grid](d.rho, self.rho_tmp, n)
        kernel_sum_density_kernel[grid](*self._walk_args(), d.rho, self.settings.density_filter == "shepard", FLUID,
                                        -1)
        filter_history[grid](d.rho, self.rho_tmp, d.rho_prev, d.kind, n)
        self.rhs_current = False

    # -- what the run loop reads -------------------------------------------------------------------
    def body_sums(self) -> np.ndarray:
        out = self._zero("body")
        d = self.d
        body_sums_kernel[blocks(self.n), THREADS](d.body, d.kind, d.mass, d.acc_p, d.acc_v, d.acc_uniform, self.n, out)
        return self._to_host(out)

    def fluid_diagnostics(self, rho0: float, center, radius: float, clump_r2: float) -> dict:
        """As NumbaBackend.fluid_diagnostics, reduced on the device."""
        out = self._zero("diag", [0.0, 0.0, 0.0, math.inf, math.inf, 0.0])
        d = self.d
        diagnostics_kernel[blocks(self.n), THREADS](d.pos, d.vel, d.rho, d.mass, d.kind, d.min_r2, self.n, rho0,
                                                    float(center[0]), float(center[1]), clump_r2, out)
        err, kinetic, count, r_min, r2_min, clumped = self._to_host(out)
        return {"max_density_error": float(err / rho0), "kinetic_energy": float(kinetic), "n_fluid": float(count),
                "clearance": float(r_min - radius), "min_pair": float(math.sqrt(r2_min)) if count else math.inf,
                "clumped_fraction": float(clumped / count) if count else 0.0}

    def _host_rows(self, names) -> dict:
        """Rows in use of the named device arrays, on the host (floating point as float64)."""
        out = {}
        for name in names:
            arr = getattr(self.d, name).copy_to_host()[: self.n]
            out[name] = arr.astype(np.float64) if arr.dtype.kind == "f" else arr
        return out

    def snapshot_fields(self) -> dict:
        rows = self._host_rows(("pos", "vel", "rho", "kind"))
        keep = rows["kind"] != DEAD
        keep &= rows["kind"] != BOUNDARY
        return {name: value[keep].copy() for name, value in rows.items()}

    ring_force = cuda_shift.ring_force  # the circle integral of the flow's traction, on the host

    def probe_values(self, points: np.ndarray, linear: bool = False) -> np.ndarray:
        """Shepard sums on the device (probes.shepard_probe); ``linear``: on a host copy (shift.linear_probe_values)."""
        points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        out = np.full((len(points), 3), np.nan)
        if linear or not len(points):
            return cuda_shift.linear_probe_values(self, points) if linear else out
        s, d = self.settings, self.d
        sums = cuda.to_device(np.zeros((len(points), 4)))
        probe_kernel[len(points), THREADS](cuda.to_device(points), d.pos, d.vel, d.rho, d.mass, d.kind, self.n,
                                           self.codes[0], s.h, s.support, self.codes[2], s.rho0, s.cs, s.p0, sums)
        sums = self._to_host(sums)
        have = sums[:, 0] > 0.0
        out[have] = sums[have, 1:] / sums[have, :1]
        return out

    # -- rows ----------------------------------------------------------------------------------------
    def ensure_room(self, extra: int) -> None:
        if self.capacity >= self.n + extra:
            return
        host = self._host_rows(ROWS)
        self._allocate(host, int((self.n + extra) * 1.25) + 16)

    def compact(self) -> None:
        """Drop the DEAD rows, keeping the order of the others (Particles.compact, Solver.compact)."""
        n = self.n
        grid = (blocks(n), THREADS)
        keep_flags[grid](self.d.kind, n, self.flags)
        self.row_scan(self.flags, n, self.index)
        m = int(self._to_host(self.index[n:n + 1])[0])
        for name, fill in ROWS.items():
            old = getattr(self.d, name)
            new = cuda.device_array_like(old)
            (scatter_kept1 if old.ndim == 1 else scatter_kept2)[grid](old, new, self.flags, self.index, n)
            _fill(new, m, self.capacity, fill)
            setattr(self.d, name, new)
        self.n = m
        self._dead = 0

    def dead_count(self) -> int:
        return self._dead

    def set_body_accel(self, ax: float, ay: float) -> None:
        self.body_accel[0] = ax
        self.body_accel[1] = ay

    def invalidate_rhs(self) -> None:
        self.rhs_current = False

    def set_time(self, t: float) -> None:
        self.time = float(t)

    # -- the scene's boundary operations -------------------------------------------------------------
    def impose_inflow(self, kinds, u, profile_code, y0, height) -> None:
        d = self.d
        impose_inflow_kernel[blocks(self.n), THREADS](d.vel, d.pos, d.kind, self.n, kinds[0], kinds[-1], u,
                                                      profile_code, y0, height)

    def update_buffers(self, x_in, x_out, x_end, buffer_width, u_in, rho_in, rho_out, profile_code, y0, height,
                       keep_volume=False):
        """The buffers' role changes and new inflow rows on the device (boundaries.update_buffers); the new rows
        are placed by a prefix sum, in the order the CPU's loop gives them."""
        d, n = self.d, self.n
        grid = (blocks(n), THREADS)
        totals = self._zero("totals")
        buffer_roles[grid](d.pos, d.rho, d.rho_prev, d.mass, d.kind, n, x_in, x_out, x_end, rho_out, self.flags,
                           totals)
        self.row_scan(self.flags, n, self.index)
        buffer_append[grid](d.pos, d.vel, d.rho, d.vel_prev, d.rho_prev, d.mass, d.kind, d.normal, d.depth, d.body, n,
                            self.flags, self.index, buffer_width, u_in, rho_in, profile_code, y0, height,
                            keep_volume)
        m_in, m_out, removed = self._to_host(totals)
        added = int(self._to_host(self.index[n:n + 1])[0])
        self.n = n + added
        self._dead += int(removed)
        return float(m_in), float(m_out), int(removed)

    def characteristic_state(self, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0, cs, p0, relax_dt, state,
                             profile_code, keep_volume=False) -> None:
        """The non-reflecting buffers (boundaries.characteristic_state): the strips summed per bin on the device,
        the bins' few numbers updated on the host (boundaries.characteristic_update), the buffers set on the device."""
        d, n = self.d, self.n
        grid = (blocks(n), THREADS)
        sums = cuda.to_device(np.zeros((state.shape[0], 6)))
        characteristic_sums_kernel[grid](d.pos, d.vel, d.rho, d.kind, n, x_in, x_out, strip, y_lo, width, u_in,
                                         eos_code, rho0, cs, p0, profile_code, sums)
        characteristic_update(self._to_host(sums), state, u_in, eos_code, rho0, cs, p0, relax_dt, profile_code)
        t0 = time.perf_counter()
        state_d = cuda.to_device(state)
        self.transfer_seconds += time.perf_counter() - t0
        characteristic_apply_kernel[grid](d.pos, d.vel, d.rho, d.kind, n, y_lo, width, u_in, eos_code, rho0, cs, p0,
                                          state_d, profile_code, d.mass, keep_volume)

    # -- checkpoint state ------------------------------------------------------------------------------
    def state(self) -> dict:
        """The CPU backend's checkpoint layout (NumbaBackend.state), so either backend resumes it."""
        rows = self._host_rows(ROWS)
        out = {name: rows[name] for name in FIELDS} | {"h": np.full(rows["rho"].shape, self.settings.h)}
        out.update({f"solver_{name}": rows[name] for name in SOLVER_STATE}, solver_tvf_acc=np.zeros(rows["vel"].shape))
        out.update(rhs_current=np.array(self.rhs_current), body_accel=self.body_accel.copy(),
                   clock=np.array([self.time, self.steps, self.dt], dtype=float), refined=np.zeros(2, dtype=np.int64))
        return out

    def restore(self, d) -> None:
        n = len(d["pos"])
        host = {name: np.asarray(d[name]) for name in FIELDS}
        host.update({name: np.asarray(d[f"solver_{name}"]) for name in SOLVER_STATE})
        host["kind"] = host["kind"].astype(np.int8)
        self._allocate(host, max(self.capacity, n + 1))
        self.n = n
        self._dead = int(np.count_nonzero(host["kind"] == DEAD))
        self.rhs_current = bool(d["rhs_current"])
        self.body_accel[:] = d["body_accel"]
        clock = d["clock"]
        self.time, self.steps, self.dt = float(clock[0]), int(clock[1]), float(clock[2])

    def threads(self) -> int:
        return 1

    @classmethod
    def for_case(cls, case, box: Box, particles: Particles) -> CudaBackend:
        return cls(solver_settings(case), box, particles, case.numerics.get("precision", "float64"))
