"""``python -m sphstudy``: see :mod:`sphstudy.cli` (the Hydra main lives there)."""
from sphstudy.cli import main

if __name__ == "__main__":  # guarded: spawned workers (joblib, dask) re-import this module
    main()
