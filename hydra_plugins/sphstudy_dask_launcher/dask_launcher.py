"""Run a Hydra sweep on dask.distributed: one future per job, each calling the same task function
(for sphstudy: run the job's case, or skip it when its run folder holds a complete result).

A job asks the workers for ``resources`` (dask worker resources, e.g. ``{GPU: 1}``): it runs only on a
worker that advertises them, as many at once as the worker has, and a job that asks for a GPU selects
the worker's own (one run per GPU).  A job whose worker dies is rescheduled by the scheduler on
another (or the restarted) worker and resumes from the run's checkpoint; a job that raises is
resubmitted ``retries`` times.  With ``address: null`` a LocalCluster (``n_workers`` processes, one
job at a time each, nanny-restarted) lives for the duration of the sweep.  Nothing heavy is imported
at module level: Hydra imports every module under ``hydra_plugins`` at start-up.
"""

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, configure_log, filter_overrides, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig

log = logging.getLogger(__name__)


def select_gpu() -> None:
    """Worker k of a LocalCluster (named 0, 1, ...) takes GPU k modulo the GPUs it sees, so n_workers = GPUs
    puts one run on each; a worker that sees one GPU (CUDA_VISIBLE_DEVICES set per worker, as dask-cuda does)
    takes that one."""
    from distributed import get_worker
    from numba import cuda

    name = str(get_worker().name)
    count = len(cuda.gpus)
    if count:
        cuda.select_device((int(name) if name.isdigit() else 0) % count)


def execute_job(idx: int, overrides: Sequence[str], hydra_context: HydraContext, config: DictConfig,
                task_function: TaskFunction, singleton_state: dict[Any, Any], numba_threads: int,
                gpu: bool = False) -> JobReturn:
    """One job on a worker (as hydra_joblib_launcher's execute_job), with the Numba threads set and, for a
    job that asked for a GPU, the worker's GPU selected."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.singleton import Singleton
    from hydra.core.utils import run_job
    from omegaconf import open_dict

    if gpu:
        select_gpu()

    if numba_threads > 0:
        os.environ["SPHSTUDY_NUMBA_THREADS"] = str(numba_threads)  # the task calls numba.set_num_threads
        try:
            import numba

            numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
        except ImportError:  # pragma: no cover
            pass
    setup_globals()
    Singleton.set_state(singleton_state)
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    HydraConfig.instance().set_config(sweep_config)
    return run_job(hydra_context=hydra_context, config=sweep_config, task_function=task_function,
                   job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")


class DaskLauncher(Launcher):
    def __init__(self, address: str | None = None, n_workers: int = 2, threads_per_worker: int = 1,
                 retries: int = 2, memory_limit: str = "auto", dashboard_address: str = ":0",
                 log_level: str = "WARNING", cluster_kwargs: dict | None = None, resources: dict | None = None,
                 worker_resources: dict | None = None) -> None:
        self.address = address
        self.n_workers = int(n_workers)
        self.threads_per_worker = int(threads_per_worker)
        self.retries = int(retries)
        self.memory_limit = memory_limit
        self.dashboard_address = dashboard_address
        self.log_level = log_level
        self.cluster_kwargs = dict(cluster_kwargs or {})
        self.resources = {str(k): float(v) for k, v in (resources or {}).items()}
        self.worker_resources = {str(k): float(v) for k, v in (worker_resources or {}).items()}
        self.config: DictConfig | None = None
        self.task_function: TaskFunction | None = None
        self.hydra_context: HydraContext | None = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config = config
        self.task_function = task_function
        self.hydra_context = hydra_context

    def _client(self):
        from dask.distributed import Client, LocalCluster

        if self.address:
            return Client(self.address), None
        threads = str(max(self.threads_per_worker, 1))
        env = {"NUMBA_NUM_THREADS": threads, "SPHSTUDY_NUMBA_THREADS": threads, "OMP_NUM_THREADS": threads}
        kwargs = dict(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                      memory_limit=self.memory_limit, dashboard_address=self.dashboard_address, env=env)
        if self.worker_resources:
            kwargs["resources"] = self.worker_resources
        kwargs.update(self.cluster_kwargs)
        cluster = LocalCluster(**kwargs)
        return Client(cluster), cluster

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from hydra.core.singleton import Singleton

        setup_globals()
        assert self.config is not None and self.task_function is not None and self.hydra_context is not None
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        import distributed  # noqa: F401 - configures its loggers, which are quietened next

        for name in ["distributed", *logging.root.manager.loggerDict]:
            if name.startswith("distributed"):
                logging.getLogger(name).setLevel(self.log_level)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        client, cluster = self._client()
        try:
            where = self.address or f"LocalCluster({self.n_workers} workers x {self.threads_per_worker} threads)"
            log.info(f"Dask launcher: {len(job_overrides)} jobs on {where}, dashboard {client.dashboard_link}")
            singleton_state = Singleton.get_state()
            futures = []
            for i, overrides in enumerate(job_overrides):
                idx = initial_job_idx + i
                log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
                futures.append(client.submit(
                    execute_job, idx, list(overrides), self.hydra_context, self.config, self.task_function,
                    singleton_state, self.threads_per_worker, "GPU" in self.resources,
                    key=f"hydra-job-{idx}-{os.getpid()}", pure=False, retries=self.retries,
                    resources=self.resources or None))
            from distributed import as_completed

            from sphstudy.progress import SweepCounter

            counter = SweepCounter(len(futures))
            labels = {f.key: " ".join(filter_overrides(o)) for f, o in zip(futures, job_overrides, strict=True)}
            for done in as_completed(futures):
                counter.finished(labels.get(done.key, ""))
            results = client.gather(futures)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        assert all(isinstance(r, JobReturn) for r in results)
        return results
