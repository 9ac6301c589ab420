"""numerics.precision=float32 on the numba backend: the fields the pair walks read stored in single precision, the
state and the arithmetic in double; the drag stays within round-off of single precision, not bit for bit."""
import numpy as np

from sphstudy.config import derive
from sphstudy.run import cylinder_run, run_case
from sphstudy.schemes import BUNDLES

SMALL = {"re": 20.0, "resolution": 6, "side": 4.0, "kernel": "wendland", "t_end": 0.8, "steady": {"enabled": False}}
MODERN = {**{k: v for k, v in BUNDLES["modern"].items() if k != "numerics"},
          "numerics": dict(BUNDLES["modern"]["numerics"])}


def _cd(cfg):
    result = run_case(derive(cfg))
    return np.asarray(result.series["t"]), np.asarray(result.series["cd"])


def test_float32_storage_keeps_the_drag_of_both_schemes_within_half_a_percent():
    for scheme in ({}, MODERN):
        ref_cfg = {**SMALL, **scheme}
        low_cfg = {**ref_cfg, "numerics": {**scheme.get("numerics", {}), "precision": "float32"}}
        (t, ref), (_, low) = _cd(ref_cfg), _cd(low_cfg)
        n = min(len(ref), len(low))
        late = t[:n] > 0.4
        gap = np.abs(low[:n][late] - ref[:n][late])
        assert gap.max() < 5e-3 * np.abs(ref[:n][late]).max(), scheme
        assert gap.max() > 0.0  # it did store in single precision


def test_float32_storage_reaches_the_walks():
    run = cylinder_run(derive({**SMALL, "numerics": {"precision": "float32"}}))
    order = np.arange(run.backend.n)
    fields, _, _ = run.backend.solver.gathered(order, run.backend.solver.codes[2])
    assert fields.dtype == np.float32
