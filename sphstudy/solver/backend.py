"""The interface between the run loop and an SPH engine (:class:`Backend`), and the engines by name.

A backend owns the particle state of one run and advances it: the step, the force sums on the
body, the fluid diagnostics, field snapshots, its state in and out of a checkpoint, and the arrays a
scene's boundary updates act on.  The run loop (:mod:`sphstudy.loop`) and the scenes
(:mod:`sphstudy.scene`) talk to it through this interface alone; ``backend=numba`` is
:class:`NumbaBackend`.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numba
import numpy as np

from ..registry import DEAD, FLUID, INFLOW, OUTFLOW
from .boundaries import characteristic_state, impose_profile, impose_velocity, update_buffers
from .numba.core import Box, Particles, Solver, SolverSettings, solver_settings
from .probes import linear_probe, ring_force, shepard_probe
from .refinement import level_counts


@runtime_checkable
class Backend(Protocol):
    """What the run loop and a scene need of an SPH engine."""

    name: str

    @property
    def time(self) -> float: ...  # simulated time, D / U units times D / U (dimensional)

    @property
    def dt(self) -> float: ...  # the last step's size

    @property
    def steps(self) -> int: ...

    @property
    def n(self) -> int: ...  # rows in use (DEAD rows included until a compaction)

    def step(self) -> None: ...

    def body_sums(self) -> np.ndarray: ...  # (Fx_p, Fy_p, Fx_v, Fy_v, Fx_uniform, Fy_uniform) on the body

    def fluid_diagnostics(self, rho0: float, center, radius: float, clump_r2: float) -> dict: ...

    def snapshot_fields(self) -> dict: ...  # pos, vel, rho, kind of the fluid and buffer particles

    def probe_values(self, points: np.ndarray, linear: bool = False) -> np.ndarray: ...  # (gauge p, u, v) per point

    def ring_force(self, center, radius: float, spacing: float) -> tuple: ...  # (Fx_p, Fy_p, Fx_rest, Fy_rest)

    def ensure_room(self, extra: int) -> None: ...

    def compact(self) -> None: ...  # drop the DEAD rows

    def dead_count(self) -> int: ...

    def set_body_accel(self, ax: float, ay: float) -> None: ...

    def invalidate_rhs(self) -> None: ...  # new particles: the stored right-hand side is not theirs

    def set_time(self, t: float) -> None: ...  # the clock of a run started from another run's fields

    # the open-boundary operations a scene's update asks for (sphstudy.solver.boundaries gives their rules)
    def impose_inflow(self, kinds, u: float, profile_code: int, y0: float, height: float) -> None: ...

    def update_buffers(self, x_in: float, x_out: float, x_end: float, buffer_width: float, u_in: float,
                       rho_in: float, rho_out: float, profile_code: int, y0: float, height: float,
                       keep_volume: bool = False) -> tuple[float, float, int]: ...  # (mass in, mass out, removed)

    def characteristic_state(self, x_in: float, x_out: float, strip: float, y_lo: float, width: float, u_in: float,
                             eos_code: int, rho0: float, cs: float, p0: float, relax_dt: float, state: np.ndarray,
                             profile_code: int, keep_volume: bool = False) -> None: ...

    def state(self) -> dict: ...

    def restore(self, state: dict) -> None: ...

    def threads(self) -> int: ...


class NumbaBackend:
    """The CPU engine: :class:`sphstudy.solver.numba.core.Solver` (Numba, threads over particles) on host arrays."""

    name = "numba"

    def __init__(self, settings: SolverSettings, box: Box, particles: Particles):
        self.particles = particles
        self.solver = Solver(settings, box, particles)
        self._body_rest = None  # spin_body: the body's particles' places

    @classmethod
    def for_case(cls, case, box: Box, particles: Particles) -> NumbaBackend:
        return cls(solver_settings(case), box, particles)

    @property
    def time(self) -> float:
        return self.solver.time

    @property
    def dt(self) -> float:
        return self.solver.dt

    @property
    def steps(self) -> int:
        return self.solver.steps

    @property
    def n(self) -> int:
        return self.particles.n

    def step(self) -> None:
        self.solver.step()

    def body_sums(self) -> np.ndarray:
        return self.solver.body_sums()

    def fluid_diagnostics(self, rho0: float, center, radius: float, clump_r2: float) -> dict:
        """Density error, kinetic energy, count, penetration of the body (in lengths, negative inside) and the
        particle disorder measures, over the FLUID particles."""
        p, n = self.particles, self.particles.n
        fluid = p.kind[:n] == FLUID
        rho = p.rho[:n][fluid]
        vel = p.vel[:n][fluid]
        pos = p.pos[:n][fluid]
        min_r2 = self.solver.min_r2[:n][fluid]
        r = np.hypot(pos[:, 0] - center[0], pos[:, 1] - center[1]) if len(pos) else np.array([np.inf])
        return {
            "max_density_error": float(np.max(np.abs(rho - rho0)) / rho0) if len(rho) else 0.0,
            "kinetic_energy": float(0.5 * np.sum(p.mass[:n][fluid] * np.sum(vel * vel, axis=1))),
            "n_fluid": float(len(rho)),
            "clearance": float(r.min() - radius),
            "min_pair": float(np.sqrt(min_r2.min())) if len(min_r2) else np.inf,
            "clumped_fraction": float(np.mean(min_r2 < clump_r2)) if len(min_r2) else 0.0,
        }

    def snapshot_fields(self) -> dict:
        p, n = self.particles, self.particles.n
        keep = (p.kind[:n] == FLUID) | (p.kind[:n] == INFLOW) | (p.kind[:n] == OUTFLOW)
        out = {"pos": p.pos[:n][keep].copy(), "vel": p.vel[:n][keep].copy(), "rho": p.rho[:n][keep].copy(),
               "kind": p.kind[:n][keep].copy()}
        if self.solver.regions is not None:
            out["level"] = self.solver.regions.levels_of(p.mass[:n][keep])
        return out

    def probe_values(self, points: np.ndarray, linear: bool = False) -> np.ndarray:
        """Gauge pressure and velocity at the points (sphstudy.solver.probes.shepard_probe, or with ``linear`` its
        linear moving-least-squares fit, linear_probe)."""
        p, st = self.particles, self.solver.settings
        code, visc, eos = self.solver.codes
        probe = linear_probe if linear else shepard_probe
        return probe(np.ascontiguousarray(points, dtype=float), p.pos, p.vel, p.rho, p.mass, p.kind, p.n, code, st.h,
                     st.support, eos, st.rho0, st.cs, st.p0)

    def ring_force(self, center, radius: float, spacing: float) -> tuple:
        """The circle integral of the flow's traction (sphstudy.solver.probes.ring_force), a point every ``spacing``
        of arc."""
        p, st = self.particles, self.solver.settings
        code, _visc, eos = self.solver.codes
        return ring_force(center, radius, spacing, p.pos, p.vel, p.rho, p.mass, p.kind, p.n, code, st.h, st.support,
                          eos, st.rho0, st.cs, st.p0, st.mu)

    def set_refinement(self, regions) -> None:
        """Split and merge after every step across ``regions`` (sphstudy.solver.refinement.Regions)."""
        self.solver.regions = regions

    def level_counts(self) -> np.ndarray:
        return level_counts(self.particles, self.solver.regions)

    def refined_counts(self) -> tuple[int, int]:
        return self.solver.refined

    def ensure_room(self, extra: int) -> None:
        p = self.particles
        if p.pos.shape[0] < p.n + extra:
            p.ensure_capacity(extra)
            self.solver.resize()

    def compact(self) -> None:
        keep = self.particles.kind[: self.particles.n] != DEAD
        self.solver.compact(keep)
        self.particles.compact(keep)

    def dead_count(self) -> int:
        return int(np.count_nonzero(self.particles.kind[: self.particles.n] == DEAD))

    def set_body_accel(self, ax: float, ay: float) -> None:
        self.solver.body_accel[0] = ax
        self.solver.body_accel[1] = ay

    def invalidate_rhs(self) -> None:
        self.solver.rhs_current = False

    def set_time(self, t: float) -> None:
        """Set the clock (a run started from another run's fields, sphstudy.warmstart)."""
        self.solver.time = float(t)

    def spin_body(self, center, omega: float) -> None:
        """Give the body's particles the velocity of a rigid rotation at ``omega`` (counter-clockwise, 1 / time)
        about ``center``, and put them back where they stood before the first call: the rotation enters the wall
        conditions and the pair terms only, the body does not turn (its particles would drift |u| dt per step)."""
        p = self.particles
        body = np.flatnonzero(p.body[: p.n])
        if self._body_rest is None or len(self._body_rest) != len(body):
            self._body_rest = p.pos[body].copy()
        rest = self._body_rest
        p.pos[body] = rest
        p.vel[body, 0] = -omega * (rest[:, 1] - center[1])
        p.vel[body, 1] = omega * (rest[:, 0] - center[0])

    def impose_inflow(self, kinds, u: float, profile_code: int, y0: float, height: float) -> None:
        """The velocity (u f(y), 0) on every row of the given kinds (sphstudy.solver.boundaries.impose_profile)."""
        p = self.particles
        for which in kinds:
            if profile_code == 0:
                impose_velocity(p.vel, p.kind, p.n, which, u)
            else:
                impose_profile(p.vel, p.pos, p.kind, p.n, which, u, profile_code, y0, height)

    def update_buffers(self, x_in, x_out, x_end, buffer_width, u_in, rho_in, rho_out, profile_code, y0, height,
                       keep_volume=False):
        """The buffers' role changes and new inflow rows (sphstudy.solver.boundaries.update_buffers); returns
        (mass that entered the fluid, mass that left it, rows removed)."""
        p, s = self.particles, self.solver
        n_old = p.n
        n_new, m_in, m_out, removed = update_buffers(
            p.pos, p.vel, p.rho, s.vel_prev, s.rho_prev, p.mass, p.kind, p.normal, p.depth, p.body, p.n, x_in, x_out,
            x_end, buffer_width, u_in, rho_in, rho_out, profile_code, y0, height, keep_volume)
        p.n = int(n_new)
        p.h[n_old: p.n] = s.h_max  # the buffers lie in the coarsest level
        return m_in, m_out, removed

    def characteristic_state(self, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0, cs, p0, relax_dt, state,
                             profile_code, keep_volume=False) -> None:
        """The non-reflecting buffers' state (sphstudy.solver.boundaries.characteristic_state), ``state`` in place."""
        p = self.particles
        characteristic_state(p.pos, p.vel, p.rho, p.kind, p.n, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0,
                             cs, p0, relax_dt, state, profile_code, p.mass, keep_volume)

    def state(self) -> dict:
        p, s = self.particles, self.solver
        d = {name: getattr(p, name)[: p.n] for name in p.FIELDS}
        d.update({f"solver_{name}": getattr(s, name)[: p.n] for name in s.STATE})
        d.update(rhs_current=np.array(s.rhs_current), body_accel=s.body_accel.copy(),
                 clock=np.array([s.time, s.steps, s.dt], dtype=float), refined=np.array(s.refined))
        return d

    def restore(self, d) -> None:
        p, s = self.particles, self.solver
        n = len(d["pos"])
        p.n = 0
        p.ensure_capacity(n + 1)
        s.resize()
        for name in p.FIELDS:
            arr = getattr(p, name)
            arr[:n] = d[name] if name in d else 0  # h: a checkpoint of one smoothing length may not hold it
            arr[n:] = DEAD if name == "kind" else 0
        p.n = n
        s.smoothing_changed()
        for name, fill in s.PER_PARTICLE.items():
            arr = getattr(s, name)
            key = f"solver_{name}"
            arr[:n] = d[key] if key in d else fill  # a checkpoint of a run whose scheme never wrote it
            arr[n:] = fill
        s.rhs_current = bool(d["rhs_current"])
        s.body_accel[:] = d["body_accel"]
        clock = d["clock"]
        s.time, s.steps, s.dt = float(clock[0]), int(clock[1]), float(clock[2])
        s.refined = tuple(int(x) for x in d["refined"]) if "refined" in d else (0, 0)

    def threads(self) -> int:
        return numba.get_num_threads()


class _CudaEngine:
    """``backend=cuda`` (sphstudy.solver.cuda.backend.CudaBackend), imported when a run asks for it: numba-cuda's
    import is not free, and a CPU run has no use for it."""

    @staticmethod
    def load():
        from .cuda.backend import CudaBackend

        return CudaBackend

    def for_case(self, case, box: Box, particles: Particles):
        return self.load().for_case(case, box, particles)


#: the engines a run can use (``backend=<name>``), each with ``for_case(case, box, particles)``
BACKENDS = {"numba": NumbaBackend, "cuda": _CudaEngine()}


def check_available(name: str) -> None:
    """Raise RuntimeError, naming the backend and what it needs, where ``backend=name`` cannot run here."""
    if name == "cuda":
        from .cuda.backend import require_device

        require_device()


def create_backend(case, box: Box, particles: Particles) -> Backend:
    """The backend ``case.config['backend']`` names, holding ``particles`` in ``box``."""
    name = case.config.get("backend", "numba")
    if name not in BACKENDS:
        raise ValueError(f"backend={name!r} is not known; allowed: {', '.join(BACKENDS)}")
    return BACKENDS[name].for_case(case, box, particles)
