"""The time loop of one run: step the backend, let the scene update its boundaries, and at each sample
let the recorders write the time series and the observers decide whether the run stops.

The loop knows the scene and the backend only through their interfaces (:mod:`sphstudy.scene`,
:class:`sphstudy.solver.backend.Backend`); what is recorded and when a run stops are small pieces
(:mod:`sphstudy.observers`), so another scene or engine plugs in without touching it.
"""
from __future__ import annotations

import math
import time

from .observers import SERIES, Stop

__all__ = ["Run", "Stop"]


class Run:
    """The state of one run: a scene, a backend, the recorders of its time series, the snapshots taken,
    and the cost so far.  Its whole state goes into a checkpoint (:mod:`sphstudy.checkpoint`)."""

    def __init__(self, case, scene, backend, recorders):
        self.case = case
        self.scene = scene
        self.backend = backend
        self.recorders = list(recorders)
        self.series = {k: [] for k in SERIES}
        self.snapshots = []
        self.next_sample = 0.0
        self.dt_first = 0.0
        self.particle_steps = 0
        self.compile_s = 0.0
        self.wall_before = 0.0  # wall seconds of earlier segments of a resumed run
        self.sample_at_start = True  # the state before the first step: t* = 0 of a run from rest
        self.segment_start = time.perf_counter()
        scene.start(backend)

    @property
    def t_star(self) -> float:
        return self.backend.time * self.case.velocity / self.case.diameter

    def wall_seconds(self) -> float:
        """Wall time of the whole run so far, earlier segments of a resumed run included."""
        return self.wall_before + time.perf_counter() - self.segment_start

    def advance(self) -> None:
        """One step of the backend, the recorders' per-step part, then the scene's boundary updates."""
        b = self.backend
        b.step()
        for rec in self.recorders:
            rec.after_step(self)
        if self.dt_first == 0.0:
            self.dt_first = b.dt
        self.particle_steps += b.n
        self.scene.update(b)

    def compact(self) -> None:
        """Drop the DEAD rows from the backend's arrays."""
        self.backend.compact()

    def sample(self) -> None:
        """Append one value to every time series (each recorder writes its own)."""
        values = {"t": self.t_star}
        for rec in self.recorders:
            values.update(rec.measure(self))
        for key, value in values.items():
            self.series.setdefault(key, []).append(float(value))

    def snapshot(self) -> dict:
        """The fields of the fluid and buffer particles now, with their t*."""
        return {"t": self.t_star, **self.backend.snapshot_fields()}

    def run_to(self, t_end_star: float, sample_every: float, observers=()) -> Stop | None:
        """Advance to t* = ``t_end_star``, sampling every ``sample_every`` t*; at each sample the observers
        are asked in order, and the first that returns a :class:`Stop` ends the loop (returned)."""
        c = self.case
        t_end = t_end_star * c.diameter / c.velocity
        sample_dt = sample_every * c.diameter / c.velocity
        if not self.series["t"] and self.sample_at_start:
            self.sample()  # t* = 0, before the first step (the impulsive start)
        first = True
        while self.backend.time < t_end - 1e-12:
            t0 = time.perf_counter()
            self.advance()
            if first:
                self.compile_s = time.perf_counter() - t0
                first = False
            if self.backend.time >= self.next_sample + sample_dt - 1e-12:
                self.next_sample += sample_dt
                self.sample()
                for obs in observers:
                    stop = obs.on_sample(self)
                    if stop is not None:
                        return stop
        return None

    # -- checkpoint state --------------------------------------------------------------------------
    def state(self) -> dict:
        d = {**self.backend.state(), **self.scene.state()}
        for rec in self.recorders:
            d.update(rec.state())
        for key, values in self.series.items():
            d["series_" + key] = values
        d["loop"] = [self.next_sample, self.dt_first, self.particle_steps]
        d["wall_seconds"] = self.wall_seconds()
        d["snapshot_count"] = len(self.snapshots)
        for i, snap in enumerate(self.snapshots):
            for key, value in snap.items():
                d[f"snapshot{i}_{key}"] = value
        return d

    def restore(self, d) -> None:
        self.backend.restore(d)
        self.scene.restore(d)
        for rec in self.recorders:
            rec.restore(d)
        length = len(d["series_t"])
        self.series = {k: list(d["series_" + k]) if "series_" + k in d else [math.nan] * length for k in SERIES}
        for key in d.files if hasattr(d, "files") else d:
            if key.startswith("series_") and key[7:] not in self.series:
                self.series[key[7:]] = list(d[key])  # the probes' series
        next_sample, dt_first, steps = (float(x) for x in d["loop"])
        self.next_sample, self.dt_first, self.particle_steps = next_sample, dt_first, int(steps)
        self.wall_before = float(d["wall_seconds"])
        self.segment_start = time.perf_counter()
        count = int(d["snapshot_count"])
        self.snapshots = [{key: (float(d[f"snapshot{i}_t"]) if key == "t" else d[f"snapshot{i}_{key}"].copy())
                           for key in ("t", "pos", "vel", "rho", "kind", "level") if f"snapshot{i}_{key}" in d}
                          for i in range(count)]

    def save_checkpoint(self, path) -> None:
        from .checkpoint import save

        save(path, self.state())

    def load_checkpoint(self, path) -> None:
        from .checkpoint import load

        with load(path) as d:
            self.restore(d)
