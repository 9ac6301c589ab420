"""Beyond the paper: how the body's wall density and the outlet's density are set, and what each costs.

The paper's wall (Section 2.4.1) integrates Eq. (1) on the fixed particles; its outlet (Section 2.4.2)
freezes each outflow particle's density.  Measured at D/dx 12, Re 60: the fixed particles'
one-sided continuity sum let the outer ring's density drift to -0.04 at the shoulders (eight times the
physical -0.005), fluid crowded onto the surface and the largest density error reached 0.19 by t* 30;
the frozen outlet let the fluid count grow 2 %.  The alternatives: ``fluid_average`` (wall density =
Shepard average of the adjacent fluid, Adami et al. 2012) and ``rho0`` (outlet holds rho0, i.e. P0).
The four combinations on the paper's base case (Section 4.2.1).
quick: D/dx 12 instead of 30, t_end 30.
"""
from sphstudy.studies import PAPER_BASE, Study

COMBINATIONS = [dict(numerics=dict(body_density=body, outflow_density=outlet))
                for body in ("continuity", "fluid_average") for outlet in ("frozen", "rho0")]

STUDY = Study(
    name="boundary", section="beyond", title="Wall and outlet density", parameter="body_density",
    base=PAPER_BASE, sweeps=({"case": COMBINATIONS},),
    quick=dict(resolution=12, t_end=30.0),
    ci_sweeps=({"case": COMBINATIONS[::3]},),
)
