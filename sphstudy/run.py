"""One cylinder run put together: the scene, the backend, the recorders and the observers, run to the
steady rule, t_end or an instability, and its result.

``run_case(case)`` returns a ``RunResult``; it never raises for a run that goes unstable: the
status, reason and t* are recorded and the history up to then is kept (a blow-up is data).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .channel import ChannelScene
from .checkpoint import CheckpointWriter, checkpoint_time
from .config import Case
from .cost import CostMeter
from .loop import Run
from .observers import (
    SERIES,
    DiagnosticsRecorder,
    ForceRecorder,
    LevelRecorder,
    ProbeRecorder,
    ProgressReporter,
    RingForceRecorder,
    SnapshotTaker,
    StabilityCheck,
    SteadyStop,
)
from .regions import case_regions
from .registry import KDK_INTEGRATORS
from .scene import StreamScene
from .solver.backend import create_backend
from .steady import lift_growing, running_mean, steady_state
from .warmstart import warm_start

__all__ = ["SERIES", "RunResult", "cylinder_run", "lift_growing", "run_case", "running_mean", "steady_state"]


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
    cost: dict = field(default_factory=dict)  # sphstudy.cost.CostMeter's estimate, measured on the first steps


#: the scenes by the name of the ``scene`` parameter
SCENES = {"stream": StreamScene, "channel": ChannelScene}


def cylinder_run(case: Case, body: bool = True) -> Run:
    """A run of the cylinder case at t = 0: the case's scene and backend, the force and diagnostics recorders
    (and the probes, when there are any).  ``body=False``: the same scene without the cylinder."""
    scene = SCENES[case.config.get("scene", "stream")](case, body=body)
    backend = create_backend(case, scene.box, scene.particles)
    recorders = [ForceRecorder(case), DiagnosticsRecorder(case)]
    regions = case_regions(case)
    if regions is not None:
        backend.set_refinement(regions)
        recorders.append(LevelRecorder(case, regions.levels))
    if scene.body() is not None:
        recorders.append(RingForceRecorder(case))
    if case.config.get("probes"):
        recorders.append(ProbeRecorder(case))
    return Run(case, scene, backend, recorders)


def run_case(case: Case, progress=None, checkpoint: Path | None = None, stop_when_steady: bool | None = None,
             output: Path | None = None) -> RunResult:
    """Run one cylinder case to steady state, t_end, or instability.

    ``progress(t_star, cd, eta_s)`` is called at each sample.  With ``checkpoint`` the run saves
    its state there every ``numerics.checkpoint_every_s`` wall seconds and resumes from it if it exists.
    ``output``: the root whose run ``numerics.start_from`` names (sphstudy.warmstart).
    """
    run = cylinder_run(case)
    if checkpoint is not None and checkpoint_time(checkpoint) is not None:
        run.load_checkpoint(Path(checkpoint))
    elif case.numerics.get("start_from"):
        if output is None:
            raise ValueError("numerics.start_from names a run: run_case needs the output root that holds it")
        warm_start(run, output)
    rule = case.steady
    if stop_when_steady is None:
        stop_when_steady = bool(rule["enabled"])
    t_now = run.series["t"][-1] if run.series["t"] else -1.0
    meter = CostMeter(case, case.config["integrator"] in KDK_INTEGRATORS, report=lambda line: print(line, flush=True))
    observers = [StabilityCheck(case), SnapshotTaker(case, after=t_now), meter]
    if stop_when_steady:
        observers.append(SteadyStop(rule))
    if progress is not None:
        observers.append(ProgressReporter(progress, case.t_end))
    if checkpoint is not None:
        observers.append(CheckpointWriter(checkpoint, case.numerics["checkpoint_every_s"]))
    stop = run.run_to(case.t_end, case.numerics["sample_every"], observers)
    status, reason, t_fail, steady = "ok", "t_end", float("nan"), {}
    if stop is not None:
        status, reason, t_fail, steady = stop.status, stop.reason, stop.t_fail, stop.steady
    if status == "ok" and not steady:
        loose = dict(rule, tol=max(rule["tol"], 1.0), t_min=0.0)
        found = steady_state(run.series["t"], run.series["cd"], run.series["cl"], loose)
        if found is not None:
            steady = dict(found, rule="t_end reached before the steady rule held; " + found["rule"].split(":")[0])
    if case.numerics.get("final_snapshot", True):
        run.snapshots.append(run.snapshot())
    series = {k: np.asarray(v, dtype=float) for k, v in run.series.items()}
    return RunResult(
        series=series, status=status, reason=reason, t_stop=float(series["t"][-1]), t_fail=t_fail,
        stop_rule=steady.get("rule", reason), wall_s=run.wall_seconds(), compile_s=run.compile_s,
        particle_steps=int(run.particle_steps), steps=int(run.backend.steps), n_particles=int(run.backend.n),
        threads=run.backend.threads(), steady=steady, scene=run.scene.summary(), snapshots=run.snapshots,
        cost=meter.estimate,
    )
