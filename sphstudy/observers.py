"""What a run records and when it stops: the recorders of its time series (the force on the body, the
flow diagnostics) and the observers asked at each sample (stability checks, snapshots, the steady
rule, progress).  Each piece has one job; :func:`sphstudy.run.run_case` puts them together."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .steady import steady_state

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

#: the series of a run with a body, from the ring integral (RingForceRecorder)
RING_SERIES = {
    "cd_ring": "Cd from the pressure, shear and momentum flux on a circle one kernel support outside the body's "
               "surface (sphstudy.solver.probes.ring_traction): the force as a finite-volume code reports it",
    "cd_ring_pressure": "pressure part of cd_ring",
    "cl_ring": "Cl from the same circle integral",
}


@dataclass
class Stop:
    """Why a run stopped before t_end: status 'ok' (steady) or 'unstable', the reason, and the t* of the
    failure or the steady answer."""

    status: str
    reason: str
    t_fail: float = math.nan
    steady: dict = field(default_factory=dict)


# -- recorders: write series at each sample ------------------------------------------------------------
class ForceRecorder:
    """The force on the body (paper Section 2.4.1) as drag and lift coefficients, split into pressure and
    viscous parts: the dt-weighted mean over the steps since the last sample (numerics.force_sampling
    interval_mean; each step's force is that of its right-hand side, at the start of the step), or the
    last step's (instant)."""

    def __init__(self, case):
        self.interval_mean = case.numerics["force_sampling"] == "interval_mean"
        self.q = 0.5 * case.rho0 * case.velocity**2 * case.diameter
        # sum of dt * (Fx_p, Fy_p, Fx_v, Fy_v, Fx_uniform) and of dt since the last sample
        self.force_sum = np.zeros(6)

    def after_step(self, run) -> None:
        if self.interval_mean:
            b = run.backend
            sums = b.body_sums()
            self.force_sum[:5] += b.dt * sums[:5]
            self.force_sum[5] += b.dt

    def measure(self, run) -> dict:
        if self.interval_mean and self.force_sum[5] > 0.0:
            fpx, fpy, fvx, fvy, f0x = self.force_sum[:5] / self.force_sum[5]
            self.force_sum[:] = 0.0
        else:
            fpx, fpy, fvx, fvy, f0x, _ = run.backend.body_sums()
        q = self.q
        return {"cd": (fpx + fvx) / q, "cd_pressure": fpx / q, "cd_viscous": fvx / q,
                "cl": (fpy + fvy) / q, "cl_pressure": fpy / q, "cl_viscous": fvy / q, "cd_pressure_uniform": f0x / q}

    def state(self) -> dict:
        return {"force_sum": self.force_sum.copy()}

    def restore(self, d) -> None:
        self.force_sum[:] = d["force_sum"]


class DiagnosticsRecorder:
    """The state of the flow at the sample: density error, kinetic energy, fluid count, step, how close the
    fluid comes to the body, particle disorder, and the mass fluxes through the thresholds since the
    last sample."""

    def __init__(self, case):
        self.case = case
        self.clump_r2 = (case.limits["clump_distance"] * case.dx) ** 2
        self.last_sample_time = 0.0

    def after_step(self, run) -> None:
        pass

    def measure(self, run) -> dict:
        c, b = self.case, run.backend
        body = run.scene.body()
        center, radius = body if body is not None else ((0.0, 0.0), -math.inf)  # no body: nothing to enter
        d = b.fluid_diagnostics(c.rho0, center, radius, self.clump_r2)
        elapsed = max(b.time - self.last_sample_time, 1e-300)
        m_in, m_out = run.scene.take_mass_flux()
        self.last_sample_time = b.time
        return {"max_density_error": d["max_density_error"], "kinetic_energy": d["kinetic_energy"],
                "n_fluid": d["n_fluid"], "dt": b.dt, "penetration": d["clearance"] / c.dx,
                "min_pair_ratio": d["min_pair"] / c.dx, "clumped_fraction": d["clumped_fraction"],
                "mass_flux_in": m_in / elapsed, "mass_flux_out": m_out / elapsed}

    def state(self) -> dict:
        return {"last_sample_time": np.array(self.last_sample_time)}

    def restore(self, d) -> None:
        self.last_sample_time = float(d["last_sample_time"])


class RingForceRecorder:
    """Drag and lift from the flow on a circle around the body (``RING_SERIES``), beside the sum over the body's
    particles: both see the same flow, so where the particle sum is noisy and the circle integral is not, the
    noise is the force sum's (the particles next to the surface), not the flow's.  Read at each sample from the
    state of that moment."""

    def __init__(self, case):
        self.q = 0.5 * case.rho0 * case.velocity**2 * case.diameter
        self.dx, self.support = case.dx, case.support

    def after_step(self, run) -> None:
        pass

    def measure(self, run) -> dict:
        center, radius = run.scene.body()
        fpx, fpy, frx, fry = run.backend.ring_force(center, radius + self.support, self.dx)
        return {"cd_ring": (fpx + frx) / self.q, "cd_ring_pressure": fpx / self.q, "cl_ring": (fpy + fry) / self.q}

    def state(self) -> dict:
        return {}

    def restore(self, d) -> None:
        pass


class LevelRecorder:
    """The live particles per refinement level, series ``n_level<k>`` (0 the finest; sphstudy.solver.refinement),
    and the splits and merges so far, ``n_splits``, ``n_merges``."""

    def __init__(self, case, levels: int):
        self.levels = levels

    def after_step(self, run) -> None:
        pass

    def measure(self, run) -> dict:
        counts, (splits, merges) = run.backend.level_counts(), run.backend.refined_counts()
        return {**{f"n_level{k}": float(c) for k, c in enumerate(counts)}, "n_splits": float(splits),
                "n_merges": float(merges)}

    def state(self) -> dict:
        return {}

    def restore(self, d) -> None:
        pass


class ProbeRecorder:
    """Pressure and velocity at the probes (``probes``: points in D from the cylinder centre), Shepard
    interpolated from the fluid (sphstudy.solver.probes): series ``p_probe<k>`` (gauge pressure P - P(rho0),
    rho0 U^2 units), ``u_probe<k>``, ``v_probe<k>``, and ``dp_probes`` = p_probe0 - p_probe1 where there are
    two or more; beside them ``p_probe<k>_linear`` and ``dp_probes_linear`` from the linear moving-least-squares
    fit (probes.linear_probe), which on a surface point extrapolates the fluid's gradient to the surface where the
    Shepard average reads the mean over the fluid's half of the support (first order in h)."""

    def __init__(self, case):
        cx, cy = case.center
        self.points = np.array([[cx + x * case.diameter, cy + y * case.diameter] for x, y in case.config["probes"]])
        self.scale = case.rho0 * case.velocity**2

    def after_step(self, run) -> None:
        pass

    def measure(self, run) -> dict:
        values = run.backend.probe_values(self.points)
        out = {}
        for k, (p, u, v) in enumerate(values):
            out[f"p_probe{k}"] = p / self.scale
            out[f"u_probe{k}"] = u / run.case.velocity
            out[f"v_probe{k}"] = v / run.case.velocity
        for k, (p, _u, _v) in enumerate(run.backend.probe_values(self.points, linear=True)):
            out[f"p_probe{k}_linear"] = p / self.scale
        if len(values) >= 2:
            out["dp_probes"] = out["p_probe0"] - out["p_probe1"]
            out["dp_probes_linear"] = out["p_probe0_linear"] - out["p_probe1_linear"]
        return out

    def state(self) -> dict:
        return {}

    def restore(self, d) -> None:
        pass


# -- observers: asked at each sample, may stop the run ------------------------------------------------
class StabilityCheck:
    """Stops a run whose last sample shows an instability (``limits``): non-finite values, density error,
    fluid inside the body, clumped particles, or a collapsed time step.  The reasons' first words are
    the classes of the stability study."""

    def __init__(self, case):
        self.limits = case.limits

    def reason(self, run) -> str | None:
        lim = self.limits
        last = {k: v[-1] for k, v in run.series.items() if v}
        if not all(math.isfinite(last[k]) for k in ("cd", "cl", "max_density_error", "kinetic_energy")):
            return "nan: non-finite force, density or energy"
        if last["max_density_error"] > lim["max_density_error"]:
            return f"density: max |rho - rho0|/rho0 = {last['max_density_error']:.3g} > {lim['max_density_error']}"
        if last["penetration"] < -lim["penetration"]:
            return f"penetration: fluid {-last['penetration']:.2f} dx inside the cylinder surface"
        if last["clumped_fraction"] > lim["clump_fraction"]:
            return (f"clumping: {100 * last['clumped_fraction']:.2f} % of fluid particles have a neighbour closer "
                    f"than {lim['clump_distance']} dx (smallest pair {last['min_pair_ratio']:.3f} dx)")
        dt = run.backend.dt
        if run.dt_first > 0 and dt < lim["dt_collapse"] * run.dt_first:
            return f"dt_collapse: dt = {dt:.3g} < {lim['dt_collapse']} x first dt"
        return None

    def on_sample(self, run):
        why = self.reason(run)
        return None if why is None else Stop("unstable", why, t_fail=run.series["t"][-1])


class SnapshotTaker:
    """Keeps the fields at the t* of ``numerics.snapshot_times`` still ahead (a resumed run has the earlier
    ones in its snapshots already)."""

    def __init__(self, case, after: float):
        times = case.numerics.get("snapshot_times", []) or []
        self.times = sorted(float(t) for t in times if float(t) > after + 1e-9)

    def on_sample(self, run):
        if self.times and run.series["t"][-1] >= self.times[0] - 1e-9:
            self.times.pop(0)
            run.snapshots.append(run.snapshot())
        return None


class SteadyStop:
    """Stops the run once the steady rule (:func:`sphstudy.steady.steady_state`) holds."""

    def __init__(self, rule: dict):
        self.rule = rule

    def on_sample(self, run):
        found = steady_state(run.series["t"], run.series["cd"], run.series["cl"], self.rule,
                             dp=run.series.get("dp_probes"))
        return None if found is None else Stop("ok", "steady", steady=found)


class ProgressReporter:
    """Calls ``progress(t_star, cd, eta_s)`` at each sample, the ETA from the loop's pace so far."""

    def __init__(self, progress, t_end_star: float):
        self.progress = progress
        self.t_end = t_end_star
        self.t0 = time.perf_counter()

    def on_sample(self, run):
        t = run.series["t"][-1]
        done = t / self.t_end
        spent = time.perf_counter() - self.t0
        eta = spent * (1 - done) / max(done, 1e-9)
        self.progress(t, run.series["cd"][-1], eta)
        return None
