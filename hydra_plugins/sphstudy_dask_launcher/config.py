"""The ``hydra/launcher=dask`` config group entry (registered when Hydra scans ``hydra_plugins``)."""

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore


@dataclass
class DaskLauncherConf:
    _target_: str = "hydra_plugins.sphstudy_dask_launcher.dask_launcher.DaskLauncher"
    # scheduler address (tcp://host:8786, or a dask-jobqueue cluster's .scheduler_address);
    # null: start a LocalCluster for the sweep and close it at the end
    address: str | None = None
    # LocalCluster only: worker processes, each running one job at a time
    n_workers: int = 2
    # Numba threads per worker (NUMBA_NUM_THREADS in the worker environment and numba.set_num_threads
    # in each job): keep n_workers x threads_per_worker <= cores
    threads_per_worker: int = 1
    # times a job is resubmitted after an exception; a worker that dies (killed, out of memory) is
    # restarted by its nanny and its job rescheduled by the scheduler (up to
    # distributed.scheduler.allowed-failures times) with no retry used
    retries: int = 2
    # LocalCluster only: memory limit per worker ('auto', '4GiB', 0 = none)
    memory_limit: str = "auto"
    # LocalCluster only: dashboard address (':0' a free port, ':8787' the usual one)
    dashboard_address: str = ":0"
    # level of the dask.distributed loggers in the launching process (INFO shows every worker event)
    log_level: str = "WARNING"
    # resources every job asks of a worker (dask.distributed worker resources), e.g. {GPU: 1} for backend=cuda
    # sweeps: a job runs only on a worker that advertises them (`dask worker ADDRESS --resources GPU=1`), and
    # with GPU it selects the worker's GPU (worker k of a LocalCluster takes GPU k), so one run per GPU
    # (typed Any, default null, so that `hydra.launcher.resources={GPU:1}` sets the mapping as typed)
    resources: Any = None
    # LocalCluster only: the resources each worker advertises, e.g. {GPU: 1} with n_workers = the GPU count
    worker_resources: Any = None
    # extra keyword arguments for LocalCluster
    cluster_kwargs: dict[str, Any] = field(default_factory=dict)


ConfigStore.instance().store(group="hydra/launcher", name="dask", node=DaskLauncherConf,
                             provider="sphstudy_dask_launcher")
