"""Beyond the paper: what each piece of the modern scheme costs and buys, one piece at a time.

The base case (Section 4.2.1: Re 60, square 8D, quintic, alpha 1.1, Morris, beta 0.07, lam 10) under the
paper's scheme with each modern piece switched on alone, and under the modern scheme with each piece
switched off alone (sphstudy.schemes.ablation_variants; the pieces: wall, open_boundary, density, integrator,
start, regularisation and the background pressure beta), each with the time-step coefficient it needs.  The
reduction (`report ablation`) gives Cd, the largest density error after t* 2, the drift of the fluid count, the
rest-pressure share of the pressure drag and the cost (particle-steps, core-seconds).
paper: D/dx 20 and 30, t_end 60.  quick: D/dx 12, t_end 20.
"""
from sphstudy.schemes import ablation_variants
from sphstudy.studies import PAPER_BASE, Study

VARIANTS = ablation_variants()

STUDY = Study(
    name="ablation", section="beyond", title="The modern scheme piece by piece", parameter="resolution",
    base=PAPER_BASE, sweeps=({"resolution": [20, 30], "case": VARIANTS},),
    quick=dict(t_end=20.0),
    quick_sweeps=({"resolution": [12], "case": VARIANTS},),
    ci_sweeps=({"case": VARIANTS[:2]},),
)
