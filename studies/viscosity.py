"""Stage 3, paper Section 4.2.3 (Table 1, Fig. 6): the viscosity formula, Eqs. (6)-(9).

Total and viscous Cd for each formula on the base setup.
quick: D/dx 12 instead of 30, t_end 30.
"""
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="viscosity", section="4.2.3", title="Viscosity formula", parameter="viscosity", base=PAPER_BASE,
    sweeps=({"viscosity": ["morris", "shao_lo", "takeda", "incompressible"]},),
    quick=dict(resolution=12, t_end=30.0),
)
