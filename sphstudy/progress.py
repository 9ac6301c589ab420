"""A sweep's progress: jobs done out of the total, the time spent and an ETA, one line per finished job
(beside each run's own progress bar).  :class:`SweepProgress` is a Hydra callback for launchers that run
the jobs in the sweeping process (basic); the dask launcher reports through :class:`SweepCounter` itself."""
from __future__ import annotations

import os
import sys
import time

from hydra.experimental.callback import Callback


def _duration(seconds: float) -> str:
    seconds = max(seconds, 0.0)
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class SweepCounter:
    """Counts finished jobs of a sweep of ``total`` and prints ``sphstudy: sweep k/N done ...`` with an ETA
    from the mean time per job so far."""

    def __init__(self, total: int, stream=None):
        self.total = int(total)
        self.done = 0
        self.t0 = time.perf_counter()
        self.stream = stream

    def eta_s(self) -> float:
        spent = time.perf_counter() - self.t0
        return spent / self.done * (self.total - self.done) if self.done else float("nan")

    def finished(self, label: str = "") -> str:
        self.done += 1
        spent = time.perf_counter() - self.t0
        line = (f"sphstudy: sweep {self.done}/{self.total} jobs done, {_duration(spent)}"
                + (f", ETA {_duration(self.eta_s())}" if self.done < self.total else "")
                + (f" (last: {label})" if label else ""))
        print(line, file=self.stream or sys.stdout, flush=True)
        return line


class SweepProgress(Callback):
    """Hydra callback: a :class:`SweepCounter` over the jobs of a multirun, counted as each job ends in
    this process (a launcher that runs jobs elsewhere, dask or joblib, leaves it silent)."""

    def __init__(self):
        self.counter = None
        self.pid = None

    def on_multirun_start(self, config, **kwargs) -> None:
        from omegaconf import OmegaConf

        from .preflight import sweep_jobs

        task = [o for o in OmegaConf.to_container(config.hydra.overrides.task, resolve=False)
                if not o.lstrip("+~").startswith("hydra")]
        self.counter = SweepCounter(len(sweep_jobs(task)))
        self.pid = os.getpid()

    def on_job_end(self, config, job_return, **kwargs) -> None:
        if self.counter is None or os.getpid() != self.pid:
            return
        try:
            label = " ".join(config.hydra.overrides.task)
        except Exception:  # noqa: BLE001 - a label is not worth failing a sweep over
            label = ""
        self.counter.finished(label)
