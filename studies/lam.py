"""Stage 5, paper Section 4.2.5 (Fig. 8): the speed of sound Cs = lam U, lam 5-20.

quick: D/dx 12 instead of 30, t_end 30.
"""
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="lam", section="4.2.5", title="Speed of sound", parameter="lam",
    base=dict(PAPER_BASE, viscosity="takeda"),
    sweeps=({"lam": [5.0, 10.0, 15.0, 20.0]},),
    quick=dict(resolution=12, t_end=30.0),
)
