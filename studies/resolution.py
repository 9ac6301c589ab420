"""Stage 7, paper Section 4.2.7 (Fig. 10): the resolution D/dx, 10-80, at Re 60 and 200.

Calibrated model: square 16 D, Takeda viscosity, quintic spline h = 1.1 dx, beta 0.07, lam 10.
quick: square 8 D and D/dx 8-20 (the paper's ladder needs up to 1.6 million particles), t_end 30.
"""
from sphstudy.studies import PAPER_CALIBRATED, Study

STUDY = Study(
    name="resolution", section="4.2.7", title="Resolution", parameter="resolution", base=PAPER_CALIBRATED,
    sweeps=({"re": [60.0, 200.0], "resolution": [10, 20, 30, 40, 60, 80]},),
    quick=dict(side=8.0, t_end=30.0),
    quick_sweeps=({"re": [60.0, 200.0], "resolution": [8, 12, 16, 20]},),
    ci_sweeps=({"resolution": [8, 9]},),
)
