"""What a run will cost: its particle count and memory before any compute (a run past the bounds is refused
then, with the parameter named), and its particle-steps and wall time to t_end from its own first steps.

The wall time is measured, not modelled: the rate (particle-steps per second) of the run's first steps after
the compile, on this machine with its threads, times the particle-steps still to go at the time step those
steps took.  It is an upper bound where the steady rule stops the run earlier.
"""
from __future__ import annotations

import math
import os
import time

#: the longest run accepted, in t* = t U / D: a cylinder wake is steady or periodic within some hundreds
MAX_T_END = 1.0e4
#: peak bytes per particle of the step: the bench's memory column gives 320-490 (paper to modern with the
#: shift, 20k-80k particles, float64); the bound takes the upper end with room
BYTES_PER_PARTICLE = 600
#: the interpreter, NumPy, Numba and the compiled kernels, independent of the particle count
BASE_BYTES = 400 * 2**20
#: the shift's mean keeps a weight and an index per neighbour slot (sphstudy.solver.numba.shift_pass.KeptWeights),
#: slots for the widest row: the lattice's neighbours with room for disorder, four times that with refinement
#: (the blend band's h reaches twice the level's)
KEPT_SLOT_BYTES, KEPT_SLACK = 12, 1.5


def machine_memory() -> int:
    """Physical memory of this machine in bytes (0 where the system does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def lattice(config: dict, layers: int) -> tuple[int, int]:
    """Lattice sites (nx, ny) of a run's validated config, its diameter 1: the domain (``stream``, its buffers
    inside it), or the channel with a buffer of ``layers`` whole layers beyond each threshold (``channel``).
    sphstudy.config.derive lays the scene out by it."""
    dx = 1.0 / config["resolution"]
    if config["scene"] == "channel":
        ch = config["channel"]
        return max(int(round(float(ch["length"]) / dx)), 1) + 2 * layers, max(int(round(float(ch["height"]) / dx)), 1)
    length = float(config["side"])
    width = length if config["domain"] == "square" else length / 2.0
    return max(int(round(length / dx)), 1), max(int(round(width / dx)), 1)


def particle_estimate(config: dict, support_over_dx: float) -> int:
    """Particles of a run from its validated config: the ``lattice`` sites, plus for the channel the wall layers
    above and below; the body's rings replace lattice sites, so they add nothing to the order of this count."""
    layers = math.ceil(support_over_dx - 1e-9)
    nx, ny = lattice(config, layers)
    return nx * (ny + 2 * layers) if config["scene"] == "channel" else nx * ny


def bytes_per_particle(config: dict, support_over_dx: float) -> float:
    """Peak bytes per particle of a run's step: BYTES_PER_PARTICLE, and with the shift less its mean
    (``numerics.shift_mean=removed``) the kept weights' slots."""
    numerics = config.get("numerics", {})
    if config.get("regularisation") != "shift" or numerics.get("shift_mean", "kept") != "removed":
        return BYTES_PER_PARTICLE
    widest = KEPT_SLACK * math.pi * support_over_dx**2 * (4 if config.get("refinement", {}).get("levels", 1) > 1 else 1)
    return BYTES_PER_PARTICLE + KEPT_SLOT_BYTES * widest


def memory_estimate(particles: int, per_particle: float = BYTES_PER_PARTICLE) -> int:
    """Peak bytes of a run of ``particles`` particles (``per_particle`` bytes each, BASE_BYTES)."""
    return int(BASE_BYTES + per_particle * particles)


def check_bounds(config: dict, support_over_dx: float, error) -> None:
    """Refuse a run past the bounds before any compute: ``t_end`` above MAX_T_END, or a particle count whose
    memory estimate passes this machine's memory.  ``error(key, value, allowed)`` builds the exception."""
    if config["t_end"] > MAX_T_END:
        raise error("t_end", config["t_end"], f"at most {MAX_T_END:g} t* (a cylinder wake is steady or periodic "
                                              "long before; a longer run is a mistyped value)")
    particles = particle_estimate(config, support_over_dx)
    need, have = memory_estimate(particles, bytes_per_particle(config, support_over_dx)), machine_memory()
    if have and need > have:
        raise error("resolution", config["resolution"],
                    f"about {particles:.3g} particles need about {need / 2**30:.3g} GiB, more than this machine's "
                    f"{have / 2**30:.3g} GiB; lower the resolution or the domain")


class CostMeter:
    """The observer that measures the run's rate over its first samples after the compile and prints, once,
    what the rest of the run will cost; its ``estimate`` goes into run.nc (``estimate_*`` attributes)."""

    #: samples to skip (the first holds the compile) and to measure over
    SKIP, MEASURE = 1, 3

    def __init__(self, case, kdk: bool, report=print):
        self.case = case
        self.kdk = kdk  # kick-drift-kick: the time step follows Cs + |u|max (solver.numba.core.Solver.choose_dt)
        self.report = report
        self.samples = 0
        self.start = None
        self.estimate: dict = {}

    def on_sample(self, run):
        self.samples += 1
        if self.samples == self.SKIP:
            self.start = (time.perf_counter(), run.particle_steps, run.backend.steps, run.backend.time)
        elif self.samples == self.SKIP + self.MEASURE and self.start is not None:
            wall0, psteps0, steps0, time0 = self.start
            seconds = time.perf_counter() - wall0
            steps = run.backend.steps - steps0
            if seconds <= 0.0 or steps <= 0:
                return None
            rate = (run.particle_steps - psteps0) / seconds
            dt = (run.backend.time - time0) / steps
            if self.kdk:
                # kick-drift-kick's CFL is on Cs + |u|max, and |u|max grows as the start ramps up and the flow
                # speeds up beside the body (to about 2 U)
                dt = min(dt, self.case.dt_cfl * self.case.cs / (self.case.cs + 2.0 * self.case.velocity))
            t_end = self.case.t_end * self.case.diameter / self.case.velocity
            to_go = max(t_end - run.backend.time, 0.0) / dt * run.backend.n
            total = run.particle_steps + to_go
            case = self.case
            memory = memory_estimate(run.backend.n, bytes_per_particle(case.config, case.support / case.dx))
            self.estimate = {"particles": int(run.backend.n), "memory_bytes": memory,
                             "particle_steps": float(total), "rate": float(rate),
                             "wall_s": float(run.wall_seconds() + to_go / rate)}
            self.report(f"sphstudy: cost: {run.backend.n} particles (about {self.estimate['memory_bytes'] / 2**20:.0f}"
                        f" MiB), {total:.3g} particle-steps to t* = {self.case.t_end:g}, about "
                        f"{self.estimate['wall_s']:.0f} s in all at {rate / 1e6:.3g} M particle-steps/s (measured "
                        f"over {steps} steps, {run.backend.threads()} thread(s)); less if the steady rule stops it")
        return None
