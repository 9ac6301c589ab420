"""The Numba backend's Python face: the time step sequence (its settings, SolverSettings, are in
sphstudy.solver.settings, and the particle arrays, Particles and Box, in sphstudy.solver.particles; both are
imported here too)."""
from __future__ import annotations

import numpy as np

from ... import registry
from ...registry import BOUNDARY, DEAD, EOS, FLUID, KERNELS, VISCOSITIES, WALLS
from ..cells import CELL_REACH, build_cells, cell_grid, gather_sorted, sorted_smoothing
from ..correction import correct_accelerations
from ..forces import body_force_sums, uniform_pressure_accel
from ..integrator import kdk_density, kdk_drift, kdk_kick, max_fluid_norm, time_step, verlet_update
from ..mixed_density import lattice_kernel_sum, mixed_summation_density
from ..particles import Box, Particles  # noqa: F401 - re-exported: callers import them from core
from ..physics import pressure
from ..refinement import daughters_needed, fluid_levels, refine
from ..settings import SolverSettings, solver_settings  # noqa: F401 - re-exported: callers import them from core
from ..shifting import R_CLUMP, SHIFT_WALL_RULES, apply_shift, fickian_shift
from ..walls import adami_wall_state
from .density_pass import boundary_fluid_average, kernel_sum_density
from .pair_pass import pair_pass
from .shift_pass import KeptWeights, shift_less_mean, shift_walk
from .step import BLOCK, pair_sums  # noqa: F401 - the bench times pair_sums through core
from .transport import transport_step


class Solver:
    """Weakly-compressible SPH (paper Section 2) on a 2D particle set.

    Each ``step`` evaluates Eqs. (1)-(2) on a fresh cell list, picks dt from Eqs. (14)-(16) and
    advances the particles: by modified Verlet (Monaghan 1994; ``integrator="paper"``) or by
    kick-drift-kick (``integrator="kdk"``).  The wall (``wall``: the paper's fixed particles with the
    mirrored velocity, or Adami et al. 2012, sphstudy.solver.walls), the density treatment (``density``:
    the paper's continuity with a re-initialisation every few steps, or delta-SPH) and the particle shift
    (``shifting``) are options of the settings.

    The per-particle arrays the solver owns besides the particles' (``PER_PARTICLE``) are kept row for
    row with them: ``resize`` after the particle arrays grow, ``compact`` when dead rows are dropped.
    """

    #: per-particle arrays of the solver, with the value of an unused row
    PER_PARTICLE = {"vel_prev": 0.0, "rho_prev": 0.0, "acc_p": 0.0, "acc_v": 0.0, "acc": 0.0, "drho": 0.0,
                    "min_r2": np.inf, "acc_uniform": 0.0, "grad_rho": 0.0, "tvf_acc": 0.0}
    #: the arrays that carry state from one step to the next (checkpointed): the Verlet history, and
    #: for kick-drift-kick the right-hand side of the last step, which the next step's first kick uses
    STATE = ("vel_prev", "rho_prev", "acc_p", "acc_v", "acc", "drho", "min_r2", "acc_uniform", "grad_rho", "tvf_acc")

    def __init__(self, settings: SolverSettings, box: Box, particles: Particles):
        self.settings = settings
        self.box = box
        self.p = particles
        self.codes = (KERNELS.code(settings.kernel), VISCOSITIES.code(settings.viscosity), EOS.code(settings.eos))
        self.wall_code = WALLS.code(settings.wall)
        # both kick-drift-kick steps: the CFL on Cs + |u|max and the renormalised delta-SPH's gradients
        self.kdk = settings.integrator in registry.KDK_INTEGRATORS
        self.one_search = settings.integrator == "kdk_one_search"
        self.delta_hc = settings.delta_coef * settings.h * settings.cs if settings.density == "delta" else 0.0
        self.antuono = settings.density == "delta" and settings.delta_form == "antuono" and self.kdk
        self.filtering = settings.density == "paper" and settings.density_filter != "none"
        self.body_accel = np.asarray(settings.body_accel, dtype=float).copy()  # the run may change it (ramp)
        self._no_h = (np.zeros(0), np.zeros(0, dtype=np.int64))  # sorted_h of a run with one smoothing length
        self._lo = np.asarray(box.lo, dtype=float)
        self._len = np.asarray(box.length, dtype=float)
        self._periodic = np.asarray(box.periodic, dtype=np.bool_)
        ncell = cell_grid(self._len, self._periodic, settings.cell_support or settings.support)
        self._ncell = ncell
        self._cell_size = self._len / ncell
        cap = self.p.pos.shape[0]
        self.vel_prev = self.p.vel.copy()
        self.rho_prev = self.p.rho.copy()
        self.acc_p = np.zeros((cap, 2))
        self.acc_v = np.zeros((cap, 2))
        self.acc = np.zeros((cap, 2))
        self.drho = np.zeros(cap)
        self.min_r2 = np.full(cap, np.inf)
        self.acc_uniform = np.zeros((cap, 2))  # the rest pressure's part of acc_p on BOUNDARY particles
        self.grad_rho = np.zeros((cap, 2))  # renormalised density gradient of delta_form="antuono", particle order
        self.tvf_acc = np.zeros((cap, 2))  # regularisation=tvf: the extra stress (solver.numba.transport)
        self._no_grad = np.zeros((0, 2))  # the full pass reads no gradients
        # the neighbour lists of pair_sums's list_mode: none, and those kdk_one_search keeps
        self._no_lists = (np.zeros((0, 0), dtype=np.uint32), np.zeros((0, 0)), np.zeros((0, 0)),
                          np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        self._lists = None
        self._list_room = 0
        self.once_scratch = None  # pairs_once's sorted-order sums (sphstudy.solver.numba.pair_pass)
        self._shift = None  # shift_particles allocates it: the default run needs no such array
        self._kept = KeptWeights()
        self.rhs_current = False  # acc / drho hold the right-hand side of the present state
        self.regions = None  # sphstudy.solver.refinement.Regions: split and merge after every step
        self.refined = (0, 0)  # (splits, merges) of the run so far
        self.smoothing_changed()
        self.time = 0.0
        self.steps = 0
        self.dt = 0.0
        self.dt_criterion = ""

    def smoothing_changed(self) -> None:
        """Take the particles' smoothing lengths (``Particles.h``; a row of 0 takes the run's h) after they were set or
        changed (refinement's split and merge): the pair walks take per-pair h_ab where any live particle's h differs
        from the run's, dt follows the smallest h, and a periodic axis must hold the cells the largest pairs reach."""
        s, p = self.settings, self.p
        hs = p.h[: p.n]
        hs[hs == 0.0] = s.h
        live = hs[p.kind[: p.n] != DEAD]
        self.variable_h = bool(np.any(live != s.h))
        self.h_min = float(live.min()) if self.variable_h else s.h
        self.h_max = float(live.max()) if self.variable_h else s.h
        reach = int(np.ceil(s.support / s.h * self.h_max / self._cell_size.min() * (1.0 - 1e-12)))
        for d in range(2):
            if self.variable_h and self._periodic[d] and self._ncell[d] < 2 * reach + 1:
                raise ValueError(f"periodic axis {d} of length {self._len[d]} is shorter than 2 {reach} + 1 cells of "
                                 f"{self._cell_size[d]:.4g}: the largest smoothing length ({self.h_max:.4g}) needs it")

    def gathered(self, order, eos_code):
        """``gather_sorted``, the fields stored in the settings' precision (the walks compute in double)."""
        p, s = self.p, self.settings
        out = gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth, eos_code, s.rho0, s.cs, s.p0)
        return (out[0].astype(np.float32), *out[1:]) if s.precision == "float32" else out

    def sorted_h(self, order, cell_sorted):
        """(sh, sreach, reach) of the pair walks at this cell order (sphstudy.solver.cells.sorted_smoothing): empty
        arrays and CELL_REACH where every particle has the run's h."""
        if not self.variable_h:
            return self._no_h[0], self._no_h[1], CELL_REACH
        sh, sreach = sorted_smoothing(order, cell_sorted, self.p.h, self.settings.support / self.settings.h,
                                      self._cell_size, self.h_max, self._ncell, self._periodic)
        return sh, sreach, int(sreach.max()) if sreach.shape[0] else CELL_REACH

    def resize(self) -> None:
        """Grow the solver's per-particle arrays to the particle arrays' capacity, keeping their rows."""
        cap = self.p.pos.shape[0]
        for name, fill in self.PER_PARTICLE.items():
            old = getattr(self, name)
            if old.shape[0] == cap:
                continue
            new = np.full((cap,) + old.shape[1:], fill)
            new[: old.shape[0]] = old
            setattr(self, name, new)

    def compact(self, keep: np.ndarray) -> None:
        """Drop the rows where ``keep`` (over the first p.n rows) is False from the solver's arrays, as
        Particles.compact does from the particles'; freed rows get the unused value."""
        n, m = keep.shape[0], int(np.count_nonzero(keep))
        for name, fill in self.PER_PARTICLE.items():
            arr = getattr(self, name)
            arr[:m] = arr[:n][keep]
            arr[m:n] = fill

    def compute_rhs(self, cells=None, lists=None) -> None:
        """Evaluate Eqs. (1)-(2) at the current state into acc_p, acc_v, acc, drho (and, with the
        Adami wall, the wall particles' density).  ``cells`` and ``lists``: the cell list and the neighbour
        lists a density pass at these same positions kept (``continuity(keep_lists=True)``); the pair sums
        then read the lists instead of searching, and drho is Eq. (1) alone (that step's density rate came
        from the density pass)."""
        s, p = self.settings, self.p
        k_code, v_code, e_code = self.codes
        if cells is None:
            cells = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        order, cell_start, cell_sorted, _ = cells
        sorted_fields = self.gathered(order, e_code)
        sh, sreach, reach = self.sorted_h(order, cell_sorted)
        if self.wall_code == 1:
            adami_wall_state(*sorted_fields, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic,
                             self._len, k_code, s.h, s.support, sh, sreach, e_code, s.rho0, s.cs, s.p0,
                             float(self.body_accel[0]), float(self.body_accel[1]), order, p.rho)
        pair_pass(self, sorted_fields, cells, (sh, sreach, reach), False, self.delta_hc if lists is None else 0.0,
                  self._no_grad, False, 0 if lists is None else 2, lists)
        p_rest = pressure(e_code, s.rho0, s.rho0, s.cs, s.p0)
        if p_rest != 0.0:  # without a rest pressure its share of the force is zero (acc_uniform stays so)
            uniform_pressure_accel(sorted_fields[0], sorted_fields[1], cell_start, cell_sorted, self._ncell, CELL_REACH,
                                   self._periodic, self._len, k_code, s.h, s.support, sh, sreach, order, p_rest,
                                   self.acc_uniform)
        if s.kernel_correction == "all":
            correct_accelerations(s, sorted_fields, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic,
                                  self._len, self.codes, self.wall_code, order, self.acc_p, self.acc_v)
        if s.regularisation == "tvf":
            self.acc_p[: p.n] += self.tvf_acc[: p.n]
        if self.wall_code == 0 and s.body_density == "fluid_average":
            # the wall density follows the fluid beside it (one step behind the pair sums, which used
            # the fields gathered above); Eq. (1) must then not move it
            boundary_fluid_average(sorted_fields[0], sorted_fields[1], cell_start, cell_sorted, self._ncell,
                                   CELL_REACH, self._periodic, self._len, k_code, s.h, s.support, order, p.rho)
        if self.wall_code == 1 or s.body_density == "fluid_average":
            wall = p.kind[: p.n] == BOUNDARY
            self.drho[: p.n][wall] = 0.0
            self.rho_prev[: p.n][wall] = p.rho[: p.n][wall]
        np.add(self.acc_p, self.acc_v, out=self.acc)
        if self.body_accel[0] or self.body_accel[1]:
            fluid = p.kind[: p.n] == FLUID
            self.acc[: p.n][fluid] += self.body_accel
        self.rhs_current = True

    def continuity(self, keep_lists: bool = False):
        """Evaluate d rho / dt alone (Eq. (1), with delta-SPH if set) at the current state into drho
        (sphstudy.solver.numba.step.pair_sums with density_only).  With ``keep_lists`` the pass also keeps each
        particle's neighbours and kernel gradients and returns (cells, lists) for ``compute_rhs`` at the
        same positions."""
        s, p = self.settings, self.p
        cells = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        order, cell_start, cell_sorted, _ = cells
        sorted_fields = self.gathered(order, self.codes[2])
        grad = self.grad_rho[order] if self.antuono else np.zeros((order.shape[0], 2))
        smoothing = self.sorted_h(order, cell_sorted)
        lists = None
        if not keep_lists:
            pair_pass(self, sorted_fields, cells, smoothing, True, self.delta_hc, grad, self.antuono)
        else:
            # a block whose row overflows repeats the pass with more room (rare: the room is 1.3 times the
            # mean neighbour count of a uniform lattice)
            while True:
                lists = self._neighbour_lists(order.shape[0])
                lists[-1][:] = 0
                pair_pass(self, sorted_fields, cells, smoothing, True, self.delta_hc, grad, self.antuono, 1, lists)
                if not lists[-1].any():
                    break
                self._list_room = int(self._list_room * 1.5) + 1
        if self.wall_code == 1 or s.body_density == "fluid_average":
            self.drho[: p.n][p.kind[: p.n] == BOUNDARY] = 0.0
        return (cells, lists) if keep_lists else None

    def _neighbour_lists(self, n_sorted: int):
        """The arrays of ``pair_sums``'s list_mode (sphstudy.solver.numba.step): (index, F, d2W/dr2, start, count,
        overflow), room for ``_list_room`` neighbours a particle on average in each block; kept from one step
        to the next (fresh pages would cost a fault each)."""
        nblock = (n_sorted + BLOCK - 1) // BLOCK
        if self._list_room == 0:
            live = self.p.kind[: self.p.n] != DEAD
            dx2 = float(np.mean(self.p.mass[: self.p.n][live] / self.p.rho[: self.p.n][live]))
            self._list_room = int(1.3 * np.pi * self.settings.support ** 2 / dx2) + 8
        row = BLOCK * self._list_room
        cached = self._lists
        if cached is None or cached[0].shape[0] < nblock or cached[0].shape[1] != row or cached[3].shape[0] < n_sorted:
            d2_row = row if self.codes[1] >= 2 else 0
            cached = (np.empty((nblock + 4, row), dtype=np.uint32), np.empty((nblock + 4, row)),
                      np.empty((nblock + 4, d2_row)), np.empty(n_sorted + 4 * BLOCK, dtype=np.int64),
                      np.empty(n_sorted + 4 * BLOCK, dtype=np.int64), np.zeros(nblock + 4, dtype=np.int64))
            self._lists = cached
        return cached

    def choose_dt(self) -> None:
        """dt from paper Eqs. (14)-(16); kick-drift-kick takes the CFL criterion on Cs + |u|max."""
        s = self.settings
        if s.dt_fixed > 0:
            self.dt, self.dt_criterion = s.dt_fixed, "fixed"
            return
        amax = max_fluid_norm(self.acc, self.p.kind, self.p.n)
        signal = s.cs + (max_fluid_norm(self.p.vel, self.p.kind, self.p.n) if self.kdk else 0.0)
        self.dt, self.dt_criterion = time_step(self.h_min, signal, s.nu, amax, s.c_cfl, s.c_visc, s.c_force)

    def step(self) -> None:
        """Advance one step: modified Verlet (the first step and every ``euler_period``-th are Euler) or
        kick-drift-kick.  With ``shifting`` the FLUID particles are then shifted (positions only)."""
        p = self.p
        if self.one_search:
            # kick-drift-kick with the density rate at the end positions: v += dt/2 a^n; x += dt v;
            # rho += dt D(x^n+1, v^n+1/2); a^n+1 from the new x and rho; v += dt/2 a^n+1.  In the density and
            # velocity this is the same Stormer-Verlet as kdk's (for the acoustic waves D is linear in v and
            # does not depend on x), so it is as stable; D at x^n+1 instead of x^n+1/2 differs at second
            # order in the perturbations.  Both sums at x^n+1 share one neighbour search: the density pass
            # keeps its lists and the full pass reads them.
            if not self.rhs_current:
                self.compute_rhs()
            self.choose_dt()
            kdk_kick(p.vel, self.acc, p.kind, p.n, 0.5 * self.dt)
            kdk_drift(p.pos, p.vel, p.kind, p.n, self.dt, self._lo, self._len, self._periodic)
            self.regularise()
            cells, lists = self.continuity(keep_lists=True)
            kdk_density(p.rho, self.drho, p.kind, p.n, self.dt)
            half = p.vel[: p.n].copy()
            kdk_kick(p.vel, self.acc, p.kind, p.n, 0.5 * self.dt)
            self.compute_rhs(cells, lists)
            p.vel[: p.n] = half
            kdk_kick(p.vel, self.acc, p.kind, p.n, 0.5 * self.dt)
        elif self.kdk:
            # kick-drift-kick: v += dt/2 a^n; x += dt/2 v; rho += dt D(x^n+1/2, v^n+1/2); x += dt/2 v; a^n+1
            # from the new x and rho; v += dt/2 a^n+1.  The density advances from the half-step state before
            # the pressure is evaluated (sphstudy.solver.numba.step.pair_sums, density_only, says why), at the midpoint
            # so that it is second order; a^n+1 starts the next step.
            if not self.rhs_current:
                self.compute_rhs()
            self.choose_dt()
            kdk_kick(p.vel, self.acc, p.kind, p.n, 0.5 * self.dt)
            kdk_drift(p.pos, p.vel, p.kind, p.n, 0.5 * self.dt, self._lo, self._len, self._periodic)
            # D at the midpoint needs the midpoint density too: rho^n + dt/2 D^n (D^n from the last pair sums)
            rho_n = p.rho[: p.n].copy()
            kdk_density(p.rho, self.drho, p.kind, p.n, 0.5 * self.dt)
            self.continuity()
            p.rho[: p.n] = rho_n
            kdk_density(p.rho, self.drho, p.kind, p.n, self.dt)
            kdk_drift(p.pos, p.vel, p.kind, p.n, 0.5 * self.dt, self._lo, self._len, self._periodic)
            self.regularise()
            # the viscous term at x^n+1 needs v^n+1: take the prediction v^n+1/2 + dt/2 a^n (error O(dt^2));
            # with v^n+1/2 itself the step would be first order in the viscous part
            half = p.vel[: p.n].copy()
            kdk_kick(p.vel, self.acc, p.kind, p.n, 0.5 * self.dt)
            self.compute_rhs()
            p.vel[: p.n] = half
            kdk_kick(p.vel, self.acc, p.kind, p.n, 0.5 * self.dt)
        else:
            self.compute_rhs()
            self.choose_dt()
            euler = self.steps % self.settings.euler_period == 0
            verlet_update(p.pos, p.vel, p.rho, self.vel_prev, self.rho_prev, self.acc, self.drho,
                          p.kind, p.n, self.dt, euler, self._lo, self._len, self._periodic)
            self.regularise(history=True)
            self.rhs_current = False
        if self.settings.shifting != "none":
            self.shift_particles()
            self.rhs_current = False
        if self.regions is not None:
            self.refine()
        self.time += self.dt
        self.steps += 1
        if self.filtering and self.steps % self.settings.density_filter_period == 0:
            self.filter_density()

    def refine(self) -> None:
        """Split and merge the FLUID particles that crossed a level's edge (sphstudy.solver.refinement, Vacondio et al.
        2013); the rows that merges leave DEAD are compacted away once they are an eighth of the rows."""
        p = self.p
        found = fluid_levels(p, self.regions)  # the rows keep their places while the arrays grow
        need = daughters_needed(p, self.regions, found)
        if p.pos.shape[0] < p.n + need:
            p.ensure_capacity(need)
            self.resize()
        extra = {name: getattr(self, name) for name in self.PER_PARTICLE}
        splits, merges = refine(p, self.regions, self.settings.h, extra, self._lo, self._len, self._periodic, found)
        self.smoothing_changed()  # h follows the particles' positions every step (Regions.smoothing)
        # the right-hand side stays current: daughters carry their parent's rates and a merged particle the
        # mass-weighted mean of its group's (an error of the first kick's half step at the few changed particles,
        # where a fresh evaluation would cost a pair pass)
        self.refined = (self.refined[0] + splits, self.refined[1] + merges)
        if self.regions.reinit_every and self.steps % self.regions.reinit_every == 0:
            self.settle_coarse_density()
        dead = p.kind[: p.n] == DEAD
        if merges and np.count_nonzero(dead) * 8 > p.n:
            self.compact(~dead)
            p.compact(~dead)

    def settle_coarse_density(self) -> None:
        """The settled coarse particles take the summation density over the lattice's own kernel sum
        (sphstudy.solver.refinement's docstring)."""
        s, p, n = self.settings, self.p, self.p.n
        fluid = p.kind[:n] == FLUID
        levels = np.zeros(n, dtype=np.int64)
        levels[fluid] = self.regions.levels_of(p.mass[:n][fluid])
        target = fluid & self.regions.settled_coarse(p.pos[:n], levels, p.h[:n], s.h)  # h: smoothing_changed's
        if not target.any():
            return
        order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, n, self._lo, self._ncell, self._cell_size)
        fields, skind, _wall = self.gathered(order, self.codes[2])
        sh, sreach, _ = self.sorted_h(order, cell_sorted)
        rho = p.rho[:n].copy()
        mixed_summation_density(fields, skind, cell_start, cell_sorted, self._ncell, sreach, self._periodic, self._len,
                                self.codes[0], sh, s.support / s.h, target[order], order, rho)
        rho[target] /= lattice_kernel_sum(self.codes[0], s.h / self.regions.dx0, s.support / s.h)
        self.rho_prev[:n][target] += rho[target] - p.rho[:n][target]
        p.rho[:n][target] = rho[target]
        self.rhs_current = False

    def _shift_pass(self):
        """What both shifts read: the FLUID rows, |u|max over them, a fresh cell list and the fields in its order,
        and the shift's scratch rows (allocated on first use); None without fluid."""
        s, p = self.settings, self.p
        fluid = p.kind[: p.n] == FLUID
        if not fluid.any():
            return None
        umax = float(np.sqrt((p.vel[: p.n][fluid] ** 2).sum(axis=1).max()))
        order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        sorted_fields = self.gathered(order, self.codes[2])
        cap = p.pos.shape[0]
        if self._shift is None or self._shift.shape[0] != cap:
            self._shift, self._shift_drho, self._shift_dvel = np.zeros((cap, 2)), np.zeros(cap), np.zeros((cap, 2))
        return fluid, s.shift_coef * s.h * umax * self.dt, order, cell_start, cell_sorted, sorted_fields

    def regularise(self, history: bool = False) -> None:
        """``regularisation=shift``: the delta+-SPH shift of the FLUID particles at the end of the drift, before the
        right-hand side (sphstudy.solver.numba.shift_pass.delta_plus_shift; Sun et al. 2017), D = shift_coef h |u|max
        dt, less its kernel average with ``shift_mean="removed"``; ``shift_correction="taylor"`` carries rho and u
        along it (and with ``history`` the step's history).  ``regularisation=tvf``: numba.transport (Adami et al.)."""
        s, p = self.settings, self.p
        found = self._shift_pass() if s.regularisation != "none" else None
        if found is None or s.regularisation == "tvf":
            return None if found is None else transport_step(self, found)
        fluid, coef_d, order, cell_start, cell_sorted, (fields, skind, wall) = found
        taylor = s.shift_correction == "taylor"
        sh, sreach, reach = self.sorted_h(order, cell_sorted)
        kept = self._kept if s.shift_mean == "removed" else None
        shift_walk((fields, skind, wall, cell_start, cell_sorted, self._ncell, reach, self._periodic, self._len,
                    self.codes[0], s.h, s.support, sh, sreach, order, coef_d, R_CLUMP, s.rho0, s.shift_cap * s.h,
                    taylor, SHIFT_WALL_RULES.index(s.shift_wall), self._shift, self._shift_drho, self._shift_dvel),
                   kept, fields.shape[0], p.n)
        if kept is not None:
            shift_less_mean(fields, skind, self.codes[0], order, self._shift, fluid,
                            s.shift_cap * (p.h[: p.n] if self.variable_h else np.full(p.n, s.h)), kept)
        apply_shift(p.pos, p.kind, p.n, self._shift, self._lo, self._len, self._periodic)
        for taken, target, change in ((taylor, p.rho, self._shift_drho), (taylor, p.vel, self._shift_dvel),
                                      (taylor and history, self.rho_prev, self._shift_drho),
                                      (taylor and history, self.vel_prev, self._shift_dvel)):
            if taken:
                target[: p.n][fluid] += change[: p.n][fluid]

    def shift_particles(self) -> None:
        """Fickian particle shift of the FLUID particles at the new positions (sphstudy.solver.shifting,
        Sun et al. 2017): D = shift_coef h |u|max dt; velocity and density stay with the particle."""
        s, p = self.settings, self.p
        found = self._shift_pass()
        if found is None:
            return
        _fluid, coef_d, order, cell_start, cell_sorted, (fields, skind, _wall) = found
        fickian_shift(fields, skind, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic, self._len,
                      self.codes[0], s.h, s.support, order, coef_d, R_CLUMP, s.rho0, s.shift_cap * s.h, self._shift)
        apply_shift(p.pos, p.kind, p.n, self._shift, self._lo, self._len, self._periodic)

    def filter_density(self) -> None:
        """Re-initialise the fluid density by a kernel sum (sphstudy.solver.filters).  The Verlet history
        moves by the same correction, rho_prev += rho_filtered - rho, so the next leapfrog step adds its
        own increment 2 dt D once to the filtered value, whatever the filter and Euler periods."""
        s, p = self.settings, self.p
        order, cell_start, cell_sorted, _ = build_cells(p.pos, p.kind, p.n, self._lo, self._ncell, self._cell_size)
        fields, skind, _wall = self.gathered(order, self.codes[2])
        fluid = p.kind[: p.n] == FLUID
        before = p.rho[: p.n][fluid]
        kernel_sum_density(fields, skind, cell_start, cell_sorted, self._ncell, CELL_REACH, self._periodic, self._len,
                           self.codes[0], s.h, s.support, order, p.rho, s.density_filter == "shepard")
        self.rho_prev[: p.n][fluid] += p.rho[: p.n][fluid] - before
        self.rhs_current = False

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
        return body_force_sums(self.p.body, self.p.kind, self.p.mass, self.acc_p, self.acc_v, self.acc_uniform,
                               self.p.n)
