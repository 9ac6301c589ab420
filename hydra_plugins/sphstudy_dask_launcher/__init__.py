"""A Hydra launcher that runs a sweep's jobs on dask.distributed (``hydra/launcher=dask``)."""
