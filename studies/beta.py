"""Stage 4, paper Section 4.2.4 (Fig. 7): the background pressure P0 = beta Cs^2 rho0.

Takeda viscosity (chosen in stage 3).  The paper does not list its beta values; these span
'as low as possible' to ideal-gas-like.  quick: D/dx 12 instead of 30, t_end 30.
"""
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="beta", section="4.2.4", title="Background pressure", parameter="beta",
    base=dict(PAPER_BASE, viscosity="takeda"),
    sweeps=({"beta": [0.02, 0.07, 0.2, 0.5, 1.0]},),
    quick=dict(resolution=12, t_end=30.0),
)
