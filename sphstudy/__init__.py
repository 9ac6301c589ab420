"""sphstudy: parameter studies of weakly-compressible SPH (drag of a 2D cylinder).

``open_study(path)`` and ``summary(ds)`` (from :mod:`sphstudy.study`) are imported lazily, so
``import sphstudy`` stays cheap (no xarray, pandas or Numba until they are used).
"""
from __future__ import annotations

__all__ = ["open_study", "summary"]


def __getattr__(name):
    if name in __all__:
        from . import study

        return getattr(study, name)
    raise AttributeError(f"module 'sphstudy' has no attribute {name!r}")
