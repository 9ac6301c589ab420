"""Beyond the paper: adaptive resolution (sphstudy.regions), the far field coarsened level by level around a body
held at the run's D/dx.

The base case (Re 60, square 8 D) under the modern bundle, pushed as its ladder in docs/schemes.md (a cross-stream
pulse of 0.1 U over t* 2-4), one lattice beside two and three levels (the far field at D/dx / 2 and / 4), so that
the Pareto chart and the resolution ladder show what each level saves and what it costs in Cd.
paper: D/dx 20 and 30, t_end 30.  quick: D/dx 16, t_end 10.
"""
from sphstudy.schemes import BUNDLES
from sphstudy.studies import PAPER_BASE, Study

MODERN = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"}
BASE = dict(PAPER_BASE, **MODERN, t_end=30.0, numerics=dict(BUNDLES["modern"]["numerics"], perturb_amplitude=0.1),
            steady={"enabled": False})
LEVELS = [{"refinement": {"levels": levels}} for levels in (1, 2, 3)]

STUDY = Study(
    name="refinement", section="beyond", title="Adaptive resolution", parameter="resolution", base=BASE,
    sweeps=({"resolution": [20, 30], "case": LEVELS},),
    quick=dict(t_end=10.0),
    quick_sweeps=({"resolution": [16], "case": LEVELS},),
    # the finest level must hold the body and two supports of blend: D/dx 16 in the 8 D box at the least
    ci_sweeps=({"resolution": [16], "side": [8.0], "case": LEVELS[:2]},),
)
