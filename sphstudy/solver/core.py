"""The Numba backend's Python face: particle arrays, settings, and the time step sequence."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import BOUNDARY, DEAD, EOS, FLUID, KERNELS, VISCOSITIES
from .filters import BODY_DENSITY, FILTERS, boundary_fluid_average, kernel_sum_density
from .forces import body_force_sums, uniform_pressure_accel
from .integrator import max_fluid_accel, time_step, verlet_update
from .kernels import SUPPORT
from .physics import pressure
from .shifting import R_CLUMP, SHIFTS, apply_shift, fickian_shift
from .step import build_cells, gather_sorted, pair_sums

#: cells are support / CELL_REACH wide; 2 scans 5 x 5 cells, about 30% fewer candidate pairs than 3 x 3
CELL_REACH = 2


@dataclass(frozen=True)
class SolverSettings:
    """Physical and numerical values a run needs; names are the registries' public names."""

    kernel: str
    viscosity: str
    eos: str
    h: float
    cs: float
    nu: float
    rho0: float = 1.0
    p0: float = 0.0
    beta_max: float = 1.5
    euler_period: int = 40
    c_cfl: float = 0.25
    c_visc: float = 0.125
    c_force: float = 0.25
    body_accel: tuple[float, float] = (0.0, 0.0)
    dt_fixed: float = 0.0  # > 0: use this step instead of Eqs. (14)-(16)
    density_filter: str = "none"  # "shepard": re-initialise fluid density every density_filter_period steps
    density_filter_period: int = 30
    body_density: str = "continuity"  # or "fluid_average" (sphstudy.solver.filters.BODY_DENSITY)
    # particle shifting (sphstudy.solver.shifting), not in the paper: "fickian" shifts FLUID particles
    # every step by D = shift_coef h |u|max dt times the concentration gradient (Sun et al. 2017);
    # 16 holds the Taylor-Green decay rate within 0.5% (tests/test_taylor_green.py)
    shifting: str = "none"
    shift_coef: float = 16.0
    shift_cap: float = 0.1  # largest shift per step, in units of h

    def __post_init__(self):
        for slot, reg in (("kernel", KERNELS), ("viscosity", VISCOSITIES), ("eos", EOS)):
            reg.code(getattr(self, slot))
        if self.h <= 0 or self.cs <= 0 or self.nu < 0 or self.rho0 <= 0:
            raise ValueError(f"need h > 0, cs > 0, nu >= 0, rho0 > 0; got {self}")
        if self.euler_period < 1:
            raise ValueError(f"euler_period={self.euler_period} must be >= 1")
        if self.density_filter not in FILTERS:
            raise ValueError(f"density_filter={self.density_filter!r} is not known; allowed: {', '.join(FILTERS)}")
        if self.body_density not in BODY_DENSITY:
            raise ValueError(f"body_density={self.body_density!r} is not known; allowed: {', '.join(BODY_DENSITY)}")
        if self.shifting not in SHIFTS:
            raise ValueError(f"shifting={self.shifting!r} is not known; allowed: {', '.join(SHIFTS)}")
        if self.shift_coef < 0 or self.shift_cap < 0:
            raise ValueError(f"need shift_coef >= 0 and shift_cap >= 0; got {self.shift_coef}, {self.shift_cap}")
        if self.density_filter_period < 1:
            raise ValueError(f"density_filter_period={self.density_filter_period} must be >= 1")

    @property
    def support(self) -> float:
        return float(SUPPORT[KERNELS.code(self.kernel)] * self.h)

    @property
    def mu(self) -> float:
        return self.rho0 * self.nu


@dataclass(frozen=True)
class Box:
    """Rectangular region [lo, lo + length]; periodic axes wrap with period ``length``."""

    lo: tuple[float, float]
    length: tuple[float, float]
    periodic: tuple[bool, bool]


@dataclass
class Particles:
    """Structure of arrays with spare capacity; rows >= n are unused."""

    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    normal: np.ndarray = None  # outward surface normal of BOUNDARY particles
    depth: np.ndarray = None  # depth of BOUNDARY particles below the surface
    body: np.ndarray = None  # True for particles whose force is reported (the cylinder)
    n: int = -1

    def __post_init__(self):
        cap = self.pos.shape[0]
        if self.n < 0:
            self.n = cap
        if self.normal is None:
            self.normal = np.zeros((cap, 2))
        if self.depth is None:
            self.depth = np.zeros(cap)
        if self.body is None:
            self.body = np.zeros(cap, dtype=bool)
        self.kind = self.kind.astype(np.int8)

    @classmethod
    def concat(cls, *parts: Particles, spare: float = 0.0) -> Particles:
        n = sum(p.n for p in parts)
        cap = n + int(spare * n)
        names = ("pos", "vel", "rho", "mass", "kind", "normal", "depth", "body")
        arrays = {}
        for name in names:
            first = getattr(parts[0], name)
            out = np.zeros((cap,) + first.shape[1:], dtype=first.dtype)
            if name == "kind":
                out[:] = DEAD
            out[:n] = np.concatenate([getattr(p, name)[: p.n] for p in parts])
            arrays[name] = out
        return cls(n=n, **arrays)

    def ensure_capacity(self, extra: int) -> None:
        cap = self.pos.shape[0]
        if self.n + extra <= cap:
            return
        new_cap = int((self.n + extra) * 1.25) + 16
        for name in ("pos", "vel", "rho", "mass", "kind", "normal", "depth", "body"):
            old = getattr(self, name)
            new = np.zeros((new_cap,) + old.shape[1:], dtype=old.dtype)
            if name == "kind":
                new[:] = DEAD
            new[:cap] = old
            setattr(self, name, new)

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind[: self.n] == kind))


class Solver:
    """Weakly-compressible SPH (paper Section 2) on a 2D particle set.

    Each ``step`` rebuilds the cell list, evaluates Eqs. (1)-(2), picks dt from Eqs. (14)-(16)
    and advances by modified Verlet (Monaghan 1994); options that the paper does not have: a
    particle shift after the update (``shifting``, sphstudy.solver.shifting) and a density
    re-initialisation every few steps (``density_filter``, sphstudy.solver.filters).
    """

    def __init__(self, settings: SolverSettings, box: Box, particles: Particles):
        self.settings = settings
        self.box = box
        self.p = particles
        self.codes = (KERNELS.code(settings.kernel), VISCOSITIES.code(settings.viscosity), EOS.code(settings.eos))
        self._lo = np.asarray(box.lo, dtype=float)
        self._len = np.asarray(box.length, dtype=float)
        self._periodic = np.asarray(box.periodic, dtype=np.bool_)
        support = settings.support
        ncell = np.maximum(np.floor(self._len * CELL_REACH / support).astype(np.int64), 1)
        for d in range(2):
            if self._periodic[d] and ncell[d] < 2 * CELL_REACH + 1:
                raise ValueError(
                    f"periodic axis {d} of length {self._len[d]} is shorter than"
                    f" {(2 * CELL_REACH + 1) / CELL_REACH} kernel supports ({support})"
                )
        self._ncell = ncell
        self._cell_size = self._len / ncell
        self.vel_prev = self.p.vel.copy()
        self.rho_prev = self.p.rho.copy()
        self.time = 0.0
        self.steps = 0
        self.dt = 0.0
        self.dt_criterion = ""
        self._alloc_rhs()

    def _alloc_rhs(self):
        cap = self.p.pos.shape[0]
        self.acc_p = np.zeros((cap, 2))
        self.acc_v = np.zeros((cap, 2))
        self.acc = np.zeros((cap, 2))
        self.drho = np.zeros(cap)
        self.min_r2 = np.full(cap, np.inf)
        self.acc_uniform = np.zeros((cap, 2))  # the rest pressure's part of acc_p on BOUNDARY particles
        self._shift = None  # shift_particles allocates it: the default run needs no such array

    def resize_history(self):
        """Keep the Verlet history arrays the size of the particle arrays after growth."""
        cap = self.p.pos.shape[0]
        if self.vel_prev.shape[0] != cap:
            vp = np.zeros((cap, 2))
            rp = np.zeros(cap)
            old = self.vel_prev.shape[0]
            vp[:old] = self.vel_prev
            rp[:old] = self.rho_prev
            self.vel_prev, self.rho_prev = vp, rp
            self._alloc_rhs()

    def compute_rhs(self) -> None:
        """Evaluate Eqs. (1)-(2) at the current state into acc_p, acc_v, acc, drho."""
        s, p = self.settings, self.p
        k_code, v_code, e_code = self.codes
        order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        sorted_fields = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth,
                                      e_code, s.rho0, s.cs, s.p0)
        pair_sums(*sorted_fields, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic,
                  self._len, k_code, v_code, s.h, s.support, s.mu, s.beta_max,
                  order, self.acc_p, self.acc_v, self.drho, self.min_r2)
        uniform_pressure_accel(sorted_fields[0], sorted_fields[1], cell_start, cell_sorted, self._ncell, CELL_REACH,
                               self._periodic, self._len, k_code, s.h, s.support, order,
                               pressure(e_code, s.rho0, s.rho0, s.cs, s.p0), self.acc_uniform)
        if s.body_density == "fluid_average":
            # the wall density follows the fluid beside it (one step behind the pair sums, which used
            # the fields gathered above); Eq. (1) must then not move it
            boundary_fluid_average(sorted_fields[0], sorted_fields[1], cell_start, cell_sorted, self._ncell,
                                   CELL_REACH, self._periodic, self._len, k_code, s.h, s.support, order, p.rho)
            wall = p.kind[: p.n] == BOUNDARY
            self.drho[: p.n][wall] = 0.0
            self.rho_prev[: p.n][wall] = p.rho[: p.n][wall]
        np.add(self.acc_p, self.acc_v, out=self.acc)
        if s.body_accel[0] or s.body_accel[1]:
            fluid = p.kind[: p.n] == FLUID
            self.acc[: p.n][fluid] += np.asarray(s.body_accel)

    def choose_dt(self) -> None:
        s = self.settings
        if s.dt_fixed > 0:
            self.dt, self.dt_criterion = s.dt_fixed, "fixed"
            return
        amax = max_fluid_accel(self.acc, self.p.kind, self.p.n)
        self.dt, self.dt_criterion = time_step(s.h, s.cs, s.nu, amax, s.c_cfl, s.c_visc, s.c_force)

    def step(self) -> None:
        """Advance one modified-Verlet step; the first step and every ``euler_period``-th are Euler.
        With ``shifting`` the FLUID particles are then shifted (positions only)."""
        self.compute_rhs()
        self.choose_dt()
        euler = self.steps % self.settings.euler_period == 0
        verlet_update(self.p.pos, self.p.vel, self.p.rho, self.vel_prev, self.rho_prev, self.acc, self.drho,
                      self.p.kind, self.p.n, self.dt, euler, self._lo, self._len, self._periodic)
        if self.settings.shifting != "none":
            self.shift_particles()
        self.time += self.dt
        self.steps += 1
        if self.settings.density_filter != "none" and self.steps % self.settings.density_filter_period == 0:
            self.filter_density()

    def shift_particles(self) -> None:
        """Fickian particle shift of the FLUID particles at the new positions (sphstudy.solver.shifting,
        Sun et al. 2017): D = shift_coef h |u|max dt; velocity and density stay with the particle."""
        s, p = self.settings, self.p
        fluid = p.kind[: p.n] == FLUID
        if not fluid.any():
            return
        umax = float(np.sqrt((p.vel[: p.n][fluid] ** 2).sum(axis=1).max()))
        order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        fields, skind, _wall = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth,
                                             self.codes[2], s.rho0, s.cs, s.p0)
        if self._shift is None or self._shift.shape[0] != p.pos.shape[0]:
            self._shift = np.zeros_like(p.pos)
        fickian_shift(fields, skind, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic, self._len,
                      self.codes[0], s.h, s.support, order, s.shift_coef * s.h * umax * self.dt, R_CLUMP,
                      s.rho0, s.shift_cap * s.h, self._shift)
        apply_shift(p.pos, p.kind, p.n, self._shift, self._lo, self._len, self._periodic)

    def filter_density(self) -> None:
        """Shepard re-initialisation of the fluid density (sphstudy.solver.filters); the Verlet
        history takes the filtered value too, so the leapfrog pair does not bring the drift back."""
        s, p = self.settings, self.p
        order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        fields, skind, _wall = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth,
                                             self.codes[2], s.rho0, s.cs, s.p0)
        kernel_sum_density(fields, skind, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic, self._len,
                        self.codes[0], s.h, s.support, order, p.rho, s.density_filter == "shepard")
        fluid = p.kind[: p.n] == FLUID
        self.rho_prev[: p.n][fluid] = p.rho[: p.n][fluid]

    def body_force_uniform(self) -> tuple[float, float]:
        """The part of body_force's pressure force that the rest pressure P(rho0) (P0 for Eq. (5))
        exerts through the particle sums, (Fx, Fy) (sphstudy.solver.forces); zero for a fluid that sits
        symmetrically around the body."""
        f = self.body_sums()
        return float(f[4]), float(f[5])

    def body_force(self) -> tuple[float, float, float, float]:
        """Force on the body from the last right-hand side: sum over its particles of m a
        (paper Section 2.4.1), as (Fx_pressure, Fy_pressure, Fx_viscous, Fy_viscous)."""
        f = self.body_sums()
        return float(f[0]), float(f[1]), float(f[2]), float(f[3])

    def body_sums(self) -> np.ndarray:
        """(Fx_p, Fy_p, Fx_v, Fy_v, Fx_uniform, Fy_uniform) of the last right-hand side, in one pass."""
        return body_force_sums(self.p.body, self.p.mass, self.acc_p, self.acc_v, self.acc_uniform, self.p.n)

