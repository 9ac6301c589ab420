"""Measure the regression values of tests/data/regression.json: ``python tests/data/measure_regression.py``.

Prints the JSON to store (NUMBA_NUM_THREADS=1; the results do not depend on the thread count).
Re-measure after a change of the solver's physics, together with raising ``store.PHYSICS_VERSION``.
"""
import json
import sys

import numpy as np

from sphstudy import store
from sphstudy.config import derive
from sphstudy.run import run_case

CYLINDER = dict(resolution=10, side=8.0, re=20.0, t_end=10.0)  # tests/test_cylinder.py TINY
CYLINDER_WINDOW = (5.0, 10.0)  # t*, (start, end]
SWEEP = dict(resolution=6, side=5.0, t_end=0.15, steady={"enabled": False})  # tests/test_sweep.py TINY


def measure() -> dict:
    r = run_case(derive(CYLINDER), stop_when_steady=False)
    s = r.series
    sel = (s["t"] > CYLINDER_WINDOW[0]) & (s["t"] <= CYLINDER_WINDOW[1])
    cylinder = {"config": CYLINDER, "window": list(CYLINDER_WINDOW), "status": r.status,
                **{f"{k}_mean": float(np.mean(s[k][sel])) for k in ("cd", "cd_pressure", "cd_viscous")}}
    sweep = {}
    for re in (20.0, 40.0):
        for alpha in (1.1, 1.2):
            r = run_case(derive(dict(SWEEP, re=re, alpha=alpha)))
            sweep[f"re={re:g} alpha={alpha:g}"] = {"status": r.status, "cd_last": float(r.series["cd"][-1]),
                                                   "cd_viscous_last": float(r.series["cd_viscous"][-1])}
    return {
        "physics_version": store.PHYSICS_VERSION,
        "rel_tol": 0.02,
        "how": ("python tests/data/measure_regression.py with NUMBA_NUM_THREADS=1 (the runs are deterministic "
                "and thread-count independent on one machine). rel_tol covers round-off differences between "
                "machines and compilers; a change larger than that is a change of the physics: re-measure "
                "and raise store.PHYSICS_VERSION."),
        "cylinder": cylinder,
        "sweep": {"config": SWEEP, "runs": sweep},
    }


if __name__ == "__main__":
    json.dump(measure(), sys.stdout, indent=1)
    print()
