"""One cylinder run: scene, time loop, force observer, stability checks, steady-state stop, checkpoints.

``run_case(case)`` returns a ``RunResult``; it never raises for a run that goes unstable: the
status, reason and t* are recorded and the history up to then is kept (a blow-up is data).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from .config import Case
from .registry import DEAD, FLUID, INFLOW, OUTFLOW
from .scene import cylinder_scene
from .solver.boundaries import characteristic_state, impose_velocity, ramp_velocity, update_buffers
from .solver.core import Solver, SolverSettings

#: the time series every run records, with units (nondimensional unless said)
SERIES = {
    "t": "t* = t U / D",
    "cd": "total drag coefficient Fx / (rho0 U^2 D / 2)",
    "cd_pressure": "pressure part of Cd",
    "cd_viscous": "viscous part of Cd",
    "cl": "total lift coefficient Fy / (rho0 U^2 D / 2)",
    "cl_pressure": "pressure part of Cl",
    "cl_viscous": "viscous part of Cl",
    "cd_pressure_uniform": "part of cd_pressure that the rest pressure P(rho0) exerts through the particle sums"
                           " (zero for a symmetric particle arrangement; sphstudy.solver.forces)",
    "max_density_error": "max |rho - rho0| / rho0 over fluid particles",
    "kinetic_energy": "kinetic energy of the fluid, rho0 U^2 D^2 units per unit span",
    "n_fluid": "number of fluid particles",
    "dt": "time step, D / U units",
    "penetration": "smallest (distance to cylinder centre - R) over fluid particles, in dx (negative: inside)",
    "min_pair_ratio": "smallest fluid-fluid pair distance / dx (particle disorder)",
    "clumped_fraction": "fraction of fluid particles with a fluid neighbour closer than limits.clump_distance dx",
    "mass_flux_in": "mass per unit time entering the fluid at the inflow threshold, rho0 U D units",
    "mass_flux_out": "mass per unit time leaving the fluid at the outflow threshold, rho0 U D units",
}


@dataclass
class RunResult:
    series: dict
    status: str  # "ok" or "unstable"
    reason: str  # why it stopped: steady rule, t_end, or the instability
    t_stop: float
    t_fail: float  # t* of the instability, NaN when stable
    stop_rule: str
    wall_s: float
    compile_s: float
    particle_steps: int
    steps: int
    n_particles: int
    threads: int
    steady: dict = field(default_factory=dict)
    scene: dict = field(default_factory=dict)
    snapshots: list = field(default_factory=list)


def running_mean(t, y, width: float):
    """Centred running mean of y(t) over ``width`` (uniform sampling assumed); the ends use what exists."""
    if width <= 0 or len(t) < 3:
        return y
    dt = (t[-1] - t[0]) / (len(t) - 1)
    k = max(int(round(width / dt)), 1)
    if k <= 1:
        return y
    csum = np.concatenate([[0.0], np.cumsum(y)])
    idx = np.arange(len(y))
    lo = np.clip(idx - k // 2, 0, len(y))
    hi = np.clip(idx + k - k // 2, 0, len(y))
    return (csum[hi] - csum[lo]) / (hi - lo)


def upward_crossings(y, hysteresis: float):
    """Indices i where y crosses zero upwards between i and i + 1, counting a crossing only after y
    has been below -hysteresis since the last one (so noise near zero does not count)."""
    out = []
    armed = False
    for i in range(len(y) - 1):
        if y[i] < -hysteresis:
            armed = True
        if armed and y[i] < 0 <= y[i + 1]:
            out.append(i)
            armed = False
    return np.asarray(out, dtype=np.int64)


def steady_state(t, cd, cl, rule: dict) -> dict | None:
    """Decide whether Cd(t) is steady and return its mean and uncertainty, else None.

    Non-shedding wake: the means of Cd over the last three windows of ``window`` t* lie within
    ``tol`` (relative) of each other (two windows alone were fooled by a transient overshoot).
    Shedding wake (Cl amplitude above
    ``cl_threshold``): Cd averaged over the last ``periods`` whole lift periods differs from the
    average over the ``periods`` before by less than ``tol``; the Strouhal number comes from the
    mean lift period.  Where the lift exceeds the threshold but is not (yet) periodic (irregular
    crossings, or fewer than 2 ``periods`` + 1 of them: at St ~ 0.14 that is ~60 t*), the mean rule
    decides, and the rule text says the lift was irregular.  Without this fallback the paper's base
    case (D/dx 30, lift 0.1-0.19 with no regular period) never stopped although its Cd sat on a
    plateau from t* 14 to 30.  The uncertainty is the spread of the averages compared.
    """
    t = np.asarray(t)
    if len(t) < 8 or t[-1] < rule["t_min"]:
        return None
    cd = np.asarray(cd)
    # particle noise puts Cl oscillations of a few hundredths at t* periods << 1 (measured St ~ 4 at
    # D/dx 12); a running mean over ``smooth`` t* removes them and keeps shedding (St ~ 0.1-0.3)
    cl_raw = np.asarray(cl)
    cl = running_mean(t, cl_raw, rule.get("smooth", 1.0))
    recent = t >= t[-1] - 2 * rule["window"]
    cl_rec = cl[recent]
    amp = 0.5 * (cl_rec.max() - cl_rec.min()) if cl_rec.size else 0.0
    if lift_growing(t, cl, rule):
        return None
    lift_note = ""
    if amp > rule["cl_threshold"]:
        periodic = _periodic_steady(t, cd, cl, cl_raw, cl_rec, amp, rule)
        if periodic == "unsteady":
            return None
        if periodic is not None:
            return periodic
        lift_note = " (lift above threshold but not periodic)"
    w = rule["window"]
    # the three windows must all lie after t_min: the start-up transient is not part of the answer
    # (with t_min alone, the Takeda base case stopped at t* 13.3 on windows reaching back to t* 1.3)
    if t[-1] - max(t[0], rule["t_min"]) < 3 * w:
        return None
    means = [cd[(t > t[-1] - (k + 1) * w) & (t <= t[-1] - k * w)].mean() for k in range(3)]
    last = means[0]
    spread = max(means) - min(means)
    if spread > rule["tol"] * abs(last):
        return None
    return {"rule": f"mean: running mean of Cd over {w:g} t* changed < {rule['tol']:g} across 3 windows{lift_note}",
            "cd": float(last), "cd_uncertainty": float(spread), "strouhal": float("nan"),
            "cl_amplitude": float(amp), "window": (float(t[-1] - w), float(t[-1]))}


def lift_growing(t, cl, rule: dict) -> bool:
    """Whether the amplitude (half range) of the smoothed lift over the last 2 ``window`` t* exceeds
    ``lift_growth`` times that of the 2 ``window`` before, above a floor of a tenth of ``cl_threshold``: a
    wake on its way to shedding has a Cd that barely moves while its lift grows, and is not steady yet."""
    growth = rule.get("lift_growth")
    # two steady windows each, so that each spans a whole shedding period (St 0.14 is 7 t*): over a shorter
    # window the half range of a steady sine depends on its phase
    w = 2 * rule["window"]
    if growth is None or t[-1] - t[0] < 2 * w:
        return False
    last = cl[t > t[-1] - w]
    before = cl[(t > t[-1] - 2 * w) & (t <= t[-1] - w)]
    if not last.size or not before.size:
        return False
    amp_last = 0.5 * (last.max() - last.min())
    amp_before = 0.5 * (before.max() - before.min())
    return amp_last > 0.1 * rule["cl_threshold"] and amp_last > growth * amp_before


def _periodic_steady(t, cd, cl, cl_raw, cl_rec, amp, rule):
    """The whole-period rule of ``steady_state``: its answer, "unsteady" when the lift is periodic
    but Cd still changes, or None when the lift has no regular period to average over."""
    centred = cl - np.mean(cl_rec)
    up = upward_crossings(centred, 0.5 * amp)
    k = int(rule["periods"])
    if len(up) < 2 * k + 1:
        return None
    # linear interpolation of the upward zero crossings
    tc = t[up] - centred[up] * (t[up + 1] - t[up]) / (centred[up + 1] - centred[up])
    periods = np.diff(tc[-2 * k - 1:])
    if np.std(periods) > 0.25 * np.mean(periods):
        return None  # irregular lift (noise, or shedding still settling)
    a, m, b = tc[-2 * k - 1], tc[-k - 1], tc[-1]
    first = cd[(t >= a) & (t < m)].mean()
    last = cd[(t >= m) & (t < b)].mean()
    if abs(last - first) > rule["tol"] * abs(last):
        return "unsteady"
    period = (b - m) / k
    sel = (t >= m) & (t < b)
    return {"rule": f"periodic: Cd over {k} whole lift periods changed < {rule['tol']:g}",
            "cd": float(last), "cd_uncertainty": float(abs(last - first)), "strouhal": float(1.0 / period),
            # RMS-based amplitude of the raw lift over whole periods: unbiased by the smoothing
            "cl_amplitude": float(np.sqrt(2.0) * np.std(cl_raw[sel])), "window": (float(m), float(b))}


class CylinderRun:
    """The state of one run; can checkpoint to and resume from an .npz file."""

    def __init__(self, case: Case, body: bool = True):
        self.case = case
        self.scene = cylinder_scene(case, body=body)
        num = case.numerics
        settings = SolverSettings(
            kernel=case.kernel, viscosity=case.viscosity, eos=case.eos, h=case.h, cs=case.cs, nu=case.nu,
            rho0=case.rho0, p0=case.p0, beta_max=num["beta_max"], euler_period=int(num["euler_period"]),
            c_cfl=num["c_cfl"], c_visc=num["c_visc"], c_force=num["c_force"],
            density_filter=num["density_filter"], density_filter_period=int(num["density_filter_period"]),
            body_density=num["body_density"], shifting=num["shifting"], shift_coef=float(num["shift_coef"]),
            wall=case.config["wall"], density=case.config["density"], delta_coef=float(num["delta_coef"]),
            delta_form=num["delta_form"],
            integrator=case.config["integrator"],
        )
        self.solver = Solver(settings, self.scene.box, self.scene.particles)
        self.characteristic = case.config["open_boundary"] == "characteristic"
        self.ramp_time = float(num["ramp_time"]) * case.diameter / case.velocity if (
            case.config["start"] == "ramp") else 0.0
        # per lateral bin, the characteristic buffers' state (sphstudy.solver.boundaries.characteristic_state)
        # bins four kernel supports wide: the strip beside a threshold is one lattice column (a wider strip lags
        # the wave it averages: a pulse's reflection was 7.4 % with the buffer width, 4.7 % with one column)
        bins = max(int(case.width / (4 * case.support)), 1)
        self.boundary_state = np.zeros((bins, 6))
        self.outlet_rate = float(num["outlet_sigma"]) * case.cs * (1.0 - case.mach**2) / case.length
        if self.ramp_time > 0:
            self.set_inflow(0.0)
        self.series = {k: [] for k in SERIES}
        self.next_sample = 0.0
        self.mass_in = 0.0
        self.mass_out = 0.0
        self.last_sample_time = 0.0
        self.dt_first = 0.0
        self.particle_steps = 0
        self.snapshots = []
        # sum of dt * (Fx_p, Fy_p, Fx_v, Fy_v, Fx_uniform) and of dt since the last sample
        self.force_sum = np.zeros(6)
        self.interval_mean = case.numerics["force_sampling"] == "interval_mean"
        self.wall_before = 0.0  # wall seconds of earlier segments of a resumed run
        self.segment_start = time.perf_counter()

    def wall_seconds(self) -> float:
        """Wall time of the whole run so far, earlier segments of a resumed run included."""
        return self.wall_before + time.perf_counter() - self.segment_start

    # -- checkpoints ---------------------------------------------------------------------------
    def state_dict(self) -> dict:
        p, s = self.scene.particles, self.solver
        d = {name: getattr(p, name)[: p.n] for name in p.FIELDS}
        d.update({f"solver_{name}": getattr(s, name)[: p.n] for name in s.STATE})
        d.update(rhs_current=np.array(s.rhs_current), body_accel=s.body_accel.copy(),
                 boundary_state=self.boundary_state.copy(),
                 scalars=np.array([s.time, s.steps, s.dt, self.next_sample, self.mass_in, self.mass_out,
                                   self.last_sample_time, self.dt_first, self.particle_steps], dtype=float))
        for key, values in self.series.items():
            d["series_" + key] = np.asarray(values, dtype=float)
        d["wall_seconds"] = np.array(self.wall_seconds())
        d["force_sum"] = self.force_sum.copy()
        d["snapshot_count"] = np.array(len(self.snapshots))
        for i, snap in enumerate(self.snapshots):
            for key, value in snap.items():
                d[f"snapshot{i}_{key}"] = np.asarray(value)
        return d

    def save_checkpoint(self, path: Path) -> None:
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, **self.state_dict())
        os.replace(tmp, path)

    def load_checkpoint(self, path: Path) -> None:
        with np.load(path) as d:
            p, s = self.scene.particles, self.solver
            n = len(d["pos"])
            p.n = 0
            p.ensure_capacity(n + 1)
            s.resize()
            for name in p.FIELDS:
                arr = getattr(p, name)
                arr[:n] = d[name]
                arr[n:] = DEAD if name == "kind" else 0
            p.n = n
            for name, fill in s.PER_PARTICLE.items():
                arr = getattr(s, name)
                key = f"solver_{name}" if f"solver_{name}" in d else name  # older files: the Verlet pair only
                if key in d:
                    arr[:n] = d[key]
                arr[n:] = fill
            s.rhs_current = bool(d["rhs_current"]) if "rhs_current" in d else False
            if "body_accel" in d:
                s.body_accel[:] = d["body_accel"]
            if "boundary_state" in d:
                self.boundary_state[:] = d["boundary_state"]
            sc = d["scalars"]
            s.time, s.steps, s.dt = float(sc[0]), int(sc[1]), float(sc[2])
            self.next_sample, self.mass_in, self.mass_out = float(sc[3]), float(sc[4]), float(sc[5])
            self.last_sample_time, self.dt_first, self.particle_steps = float(sc[6]), float(sc[7]), int(sc[8])
            # a checkpoint written before a series existed gets NaN for its past samples
            length = len(d["series_t"])
            self.series = {k: list(d["series_" + k]) if "series_" + k in d else [math.nan] * length for k in SERIES}
            if "force_sum" in d:
                self.force_sum[:] = d["force_sum"]
            if "wall_seconds" in d:
                self.wall_before = float(d["wall_seconds"])
                self.segment_start = time.perf_counter()
            count = int(d["snapshot_count"]) if "snapshot_count" in d else 0
            self.snapshots = [{key: (float(d[f"snapshot{i}_t"]) if key == "t" else d[f"snapshot{i}_{key}"].copy())
                               for key in ("t", "pos", "vel", "rho")} for i in range(count)]

    # -- the loop ----------------------------------------------------------------------------------
    def set_inflow(self, t: float) -> float:
        """The inflow velocity at time t (start=ramp: rising to U over ramp_time, the fluid pushed along by
        the same acceleration as a body force); returns it.  During the ramp the paper's outlet moves
        at it too, since its particles would otherwise stay frozen at the rest they started from."""
        p, s, c = self.scene.particles, self.solver, self.case
        if self.ramp_time <= 0:
            return c.velocity
        u_in, du = ramp_velocity(t, self.ramp_time, c.velocity)
        s.body_accel[0] = du
        if t <= self.ramp_time:
            impose_velocity(p.vel, p.kind, p.n, INFLOW, u_in)
            if not self.characteristic:
                impose_velocity(p.vel, p.kind, p.n, OUTFLOW, u_in)
        return u_in

    def advance(self) -> None:
        """One solver step plus the buffer role changes and the buffers' state."""
        p, s, sc = self.scene.particles, self.solver, self.scene
        s.step()
        if self.interval_mean:
            # the step's force is that of its right-hand side, at the start of the step
            sums = s.body_sums()
            self.force_sum[:5] += s.dt * sums[:5]
            self.force_sum[5] += s.dt
        if self.dt_first == 0.0:
            self.dt_first = s.dt
        self.particle_steps += p.n
        n_inflow_max = self.case.ny + 1
        if p.pos.shape[0] < p.n + n_inflow_max:
            p.ensure_capacity(n_inflow_max)
            s.resize()
        c = self.case
        u_in = self.set_inflow(s.time)
        n_new, m_in, m_out, removed = update_buffers(
            p.pos, p.vel, p.rho, s.vel_prev, s.rho_prev, p.mass, p.kind, p.normal, p.depth, p.body, p.n,
            sc.x_in, sc.x_out, sc.x_end, sc.buffer_width, u_in, c.rho0,
            c.rho0 if c.numerics["outflow_density"] == "rho0" else -1.0)
        p.n = n_new
        if m_in > 0.0:
            # particles that just entered the fluid have no right-hand side yet (buffer rows get none):
            # kick-drift-kick must not start their first step from a zero acceleration
            s.rhs_current = False
        if self.characteristic:
            characteristic_state(p.pos, p.vel, p.rho, p.kind, p.n, sc.x_in, sc.x_out, c.dx,
                                 sc.box.lo[1], sc.box.length[1], u_in, s.codes[2], c.rho0, c.cs, c.p0,
                                 self.outlet_rate * s.dt, self.boundary_state)
        self.mass_in += m_in
        self.mass_out += m_out
        if removed and np.count_nonzero(p.kind[: p.n] == DEAD) > 0.05 * p.n:
            self.compact()

    def compact(self) -> None:
        """Drop the DEAD rows from the particles and, row for row, from the solver's arrays."""
        p, s = self.scene.particles, self.solver
        keep = p.kind[: p.n] != DEAD
        s.compact(keep)
        p.compact(keep)

    def sample(self) -> None:
        """Record the force on the cylinder (paper Section 2.4.1) and the diagnostics: the force as its
        dt-weighted mean over the steps since the last sample (numerics.force_sampling interval_mean),
        or that of the last step (instant); the other diagnostics at this instant."""
        c, p, s = self.case, self.scene.particles, self.solver
        n = p.n
        if self.interval_mean and self.force_sum[5] > 0.0:
            fpx, fpy, fvx, fvy, f0x = self.force_sum[:5] / self.force_sum[5]
            self.force_sum[:] = 0.0
        else:
            fpx, fpy, fvx, fvy, f0x, _ = s.body_sums()
        q = 0.5 * c.rho0 * c.velocity**2 * c.diameter
        fluid = p.kind[:n] == FLUID
        rho = p.rho[:n][fluid]
        vel = p.vel[:n][fluid]
        pos = p.pos[:n][fluid]
        t_star = s.time * c.velocity / c.diameter
        elapsed = max(s.time - self.last_sample_time, 1e-300)
        r = np.hypot(pos[:, 0] - c.center[0], pos[:, 1] - c.center[1]) if len(pos) else np.array([np.inf])
        min_r2 = s.min_r2[:n][fluid]
        values = {
            "t": t_star, "cd": (fpx + fvx) / q, "cd_pressure": fpx / q, "cd_viscous": fvx / q,
            "cl": (fpy + fvy) / q, "cl_pressure": fpy / q, "cl_viscous": fvy / q, "cd_pressure_uniform": f0x / q,
            "max_density_error": float(np.max(np.abs(rho - c.rho0)) / c.rho0) if len(rho) else 0.0,
            "kinetic_energy": float(0.5 * np.sum(p.mass[:n][fluid] * np.sum(vel * vel, axis=1))),
            "n_fluid": float(len(rho)), "dt": s.dt,
            "penetration": float((r.min() - c.radius) / c.dx),
            "min_pair_ratio": float(np.sqrt(min_r2.min()) / c.dx) if len(min_r2) else np.inf,
            "clumped_fraction": (float(np.mean(min_r2 < (c.limits["clump_distance"] * c.dx) ** 2))
                                 if len(min_r2) else 0.0),
            "mass_flux_in": self.mass_in / elapsed, "mass_flux_out": self.mass_out / elapsed,
        }
        for k, v in values.items():
            self.series[k].append(float(v))
        self.mass_in = self.mass_out = 0.0
        self.last_sample_time = s.time

    def check(self) -> str | None:
        """Return the instability reason of the last sample, or None (classes used by the stability study)."""
        lim = self.case.limits
        last = {k: v[-1] for k, v in self.series.items() if v}
        if not all(math.isfinite(last[k]) for k in ("cd", "cl", "max_density_error", "kinetic_energy")):
            return "nan: non-finite force, density or energy"
        if last["max_density_error"] > lim["max_density_error"]:
            return f"density: max |rho - rho0|/rho0 = {last['max_density_error']:.3g} > {lim['max_density_error']}"
        if last["penetration"] < -lim["penetration"]:
            return f"penetration: fluid {-last['penetration']:.2f} dx inside the cylinder surface"
        if last["clumped_fraction"] > lim["clump_fraction"]:
            return (f"clumping: {100 * last['clumped_fraction']:.2f} % of fluid particles have a neighbour closer "
                    f"than {lim['clump_distance']} dx (smallest pair {last['min_pair_ratio']:.3f} dx)")
        if self.dt_first > 0 and self.solver.dt < lim["dt_collapse"] * self.dt_first:
            return f"dt_collapse: dt = {self.solver.dt:.3g} < {lim['dt_collapse']} x first dt"
        return None

    def snapshot(self) -> dict:
        p = self.scene.particles
        n = p.n
        keep = (p.kind[:n] == FLUID) | (p.kind[:n] == INFLOW) | (p.kind[:n] == OUTFLOW)
        return {"t": self.solver.time * self.case.velocity / self.case.diameter,
                "pos": p.pos[:n][keep].copy(), "vel": p.vel[:n][keep].copy(), "rho": p.rho[:n][keep].copy()}


def run_case(case: Case, progress=None, checkpoint: Path | None = None, stop_when_steady: bool | None = None
             ) -> RunResult:
    """Run one cylinder case to steady state, t_end, or instability.

    ``progress(t_star, cd, eta_s)`` is called at each sample.  With ``checkpoint`` the run saves
    its state there every ``numerics.checkpoint_every_s`` wall seconds and resumes from it if it exists.
    """
    run = CylinderRun(case)
    if checkpoint is not None and Path(checkpoint).exists():
        run.load_checkpoint(Path(checkpoint))
    rule = case.steady
    if stop_when_steady is None:
        stop_when_steady = bool(rule["enabled"])
    sample_dt = case.numerics["sample_every"] * case.diameter / case.velocity
    # times already passed were taken before a resume (they are in run.snapshots)
    t_now = run.series["t"][-1] if run.series["t"] else -1.0
    snap_times = sorted(float(t) for t in case.numerics.get("snapshot_times", []) or [] if float(t) > t_now + 1e-9)
    t_end = case.t_end * case.diameter / case.velocity
    status, reason, t_fail, steady = "ok", "t_end", float("nan"), {}
    compile_s = 0.0
    last_ckpt = time.perf_counter()
    s = run.solver
    if not run.series["t"]:
        run.sample()  # t* = 0, before the first step (the impulsive start)
    t_loop0 = time.perf_counter()
    first = True
    while s.time < t_end - 1e-12:
        t0 = time.perf_counter()
        run.advance()
        if first:
            compile_s = time.perf_counter() - t0
            first = False
        if s.time >= run.next_sample + sample_dt - 1e-12:
            run.next_sample += sample_dt
            run.sample()
            why = run.check()
            if why is not None:
                status, reason = "unstable", why
                t_fail = run.series["t"][-1]
                break
            if snap_times and run.series["t"][-1] >= snap_times[0] - 1e-9:
                snap_times.pop(0)
                run.snapshots.append(run.snapshot())
            if stop_when_steady:
                found = steady_state(run.series["t"], run.series["cd"], run.series["cl"], rule)
                if found is not None:
                    steady = found
                    reason = "steady"
                    break
            if progress is not None:
                done = s.time / t_end
                spent = time.perf_counter() - t_loop0
                eta = spent * (1 - done) / max(done, 1e-9)
                progress(run.series["t"][-1], run.series["cd"][-1], eta)
            if checkpoint is not None and time.perf_counter() - last_ckpt > case.numerics["checkpoint_every_s"]:
                run.save_checkpoint(Path(checkpoint))
                last_ckpt = time.perf_counter()
    if status == "ok" and not steady:
        loose = dict(rule, tol=max(rule["tol"], 1.0), t_min=0.0)
        found = steady_state(run.series["t"], run.series["cd"], run.series["cl"], loose)
        if found is not None:
            steady = dict(found, rule="t_end reached before the steady rule held; " + found["rule"].split(":")[0])
    if case.numerics.get("final_snapshot", True):
        run.snapshots.append(run.snapshot())
    series = {k: np.asarray(v, dtype=float) for k, v in run.series.items()}
    sc = run.scene
    return RunResult(
        series=series, status=status, reason=reason, t_stop=float(series["t"][-1]), t_fail=t_fail,
        stop_rule=steady.get("rule", reason), wall_s=run.wall_seconds(), compile_s=compile_s,
        particle_steps=int(run.particle_steps), steps=int(s.steps), n_particles=int(sc.particles.n),
        threads=numba.get_num_threads(), steady=steady,
        scene={"n_body": sc.n_body, "body_area_error": sc.body_area_error, "hole_area_error": sc.hole_area_error,
               "n_initial": int(sc.particles.n)},
        snapshots=run.snapshots,
    )
