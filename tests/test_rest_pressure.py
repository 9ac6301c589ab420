"""The rest pressure and the drag: with the linear equation of state (paper Eq. (4)) the background pressure
beta does not enter the run, so a channel run's force history is the same for every beta; with Eq. (5)'s
background pressure it is not (the rest pressure acts through the particle sums of a disordered arrangement)."""
from __future__ import annotations

import numpy as np

from sphstudy.config import derive
from sphstudy.run import cylinder_run
from sphstudy.schemes import BUNDLES


def force_history(eos: str, beta: float, steps: int = 60) -> np.ndarray:
    """(Fx, Fy) on the cylinder over ``steps`` steps of a short channel (Re 20, D/dx 8) under the modern scheme
    with the shift."""
    bundle = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"}
    case = derive({"scene": "channel", "re": 20.0, "resolution": 8, "t_end": 1.0, **bundle, "eos": eos, "beta": beta,
                   "regularisation": "shift", "numerics": dict(BUNDLES["modern"]["numerics"]),
                   "channel": {"length": 5.0}})
    run = cylinder_run(case)
    out = []
    for _ in range(steps):
        run.advance()
        f = run.backend.body_sums()
        out.append((f[0] + f[2], f[1] + f[3]))
    return np.array(out)


def test_linear_state_makes_the_force_independent_of_beta():
    assert np.array_equal(force_history("linear", 0.02), force_history("linear", 0.2))


def test_background_pressure_changes_the_force():
    low, high = force_history("background", 0.02), force_history("background", 0.2)
    assert np.abs(low - high).max() > 1e-3 * np.abs(low).max()
