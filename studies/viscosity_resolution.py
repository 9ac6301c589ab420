"""Stage 3 continued (Table 1): where each viscosity formula's Cd converges with resolution.

The paper reports Table 1 at D/dx 30 only.  At D/dx 30 the Takeda and incompressible formulas end on
the density bound near t* 21-25 before any steady rule holds, so one number at one
resolution cannot say whether they differ from the paper through resolution or through the method.
This study repeats the base case of Section 4.2.3 at three resolutions for every formula; the
reduction (`report table1_convergence`) compares them over one common window of t* that every run
reaches (COMMON_WINDOW in sphstudy/report/analysis.py) as well as by their steady (or before-failure) Cd.
paper: every formula at D/dx 20 and 30; Takeda and incompressible also at D/dx 45 (131k particles, about
1.7 core-hours each to t* 21 on the 2-core dev machine).  Morris and Shao-Lo are within 5 % (total) and
10 % (viscous) of the paper at D/dx 30, so their D/dx 45 rungs are left out to spend the cores on the two
formulas that are not; add them to `sweeps` to extend the ladder.  At D/dx 45 both ended on the density
bound by t* 3.5, on fluid points that the lattice had put within 0.01 dx of the surface; so the two are
also run at D/dx 30 and 45 with those points removed (numerics.surface_clearance 0.25 dx).  And Takeda
with the wall density that follows the fluid (numerics.body_density=fluid_average) at D/dx 12, 20, 30,
to t* 16 only (the window's end): does the window Cd converge once the wall layer keeps its symmetry?
quick: every formula at D/dx 8, 12, 16 and t_end 30.
Measured (README "Table 1 against resolution"): Takeda's window Cd 1.782 / 1.852 / 1.882 at D/dx
20 / 30 / 45 (the last with the clearance; D/dx 20 with the interval-mean force sampling), 9-10 % above the paper's
1.73; all four formulas within 1 % of each other at D/dx 30.
"""
from sphstudy.studies import PAPER_BASE, Study

#: the scene option that keeps fluid lattice points 0.25 dx off the surface (sphstudy.scene), run to the
#: window's end only
CLEARANCE = dict(numerics=dict(surface_clearance=0.25), t_end=16.0)
#: the wall whose density follows the fluid (sphstudy.solver.filters), run to the window's end only
FLUID_AVERAGE_WALL = dict(numerics=dict(body_density="fluid_average"), t_end=16.0)

STUDY = Study(
    name="viscosity_resolution", section="4.2.3", title="Viscosity formula against resolution",
    parameter="resolution", base=PAPER_BASE,
    sweeps=({"viscosity": ["morris", "shao_lo", "takeda", "incompressible"], "resolution": [20, 30]},
            {"viscosity": ["takeda", "incompressible"], "resolution": [45]},
            {"viscosity": ["takeda", "incompressible"], "resolution": [30, 45], "case": [CLEARANCE]},
            {"viscosity": ["takeda"], "resolution": [12, 20, 30], "case": [FLUID_AVERAGE_WALL]}),
    quick=dict(t_end=30.0),
    quick_sweeps=({"viscosity": ["morris", "shao_lo", "takeda", "incompressible"], "resolution": [8, 12, 16]},),
    ci_sweeps=({"viscosity": ["morris", "takeda"], "resolution": [8, 9]},),
)
