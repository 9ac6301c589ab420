"""Stage 1, paper Section 4.2.1 (Fig. 4): the kernel.

Base setup of Section 4.2 (Re 60, square 8D, D/dx 30, h = 1.1 dx, Morris viscosity,
P0 = 0.07 Cs^2 rho0, Cs = 10 U); the kernel varies.
quick: D/dx 12 instead of 30 (about 7x fewer particles, 2.5x fewer steps), t_end 30.
"""
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="kernel", section="4.2.1", title="Kernel", parameter="kernel", base=PAPER_BASE,
    sweeps=({"kernel": ["quadratic", "cubic", "wendland", "quintic"]},),
    quick=dict(resolution=12, t_end=30.0),
)
