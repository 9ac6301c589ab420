"""Where methods fail (beyond the paper): combinations where the paper or the physics predicts trouble.

Each run goes until it fails or finishes; failures are classified (nan, density, penetration,
clumping, dt_collapse) with the t* at which they happened.  Each sweep is one panel of the map.
- alpha 0.9 / 1.0 / 1.1 against beta 0 / 0.07: the paper's early-ending runs, and tensile
  instability without background pressure (particles clump in the low-pressure wake);
- lam 5 / 10 against the three EOS (ideal gas, linear, background);
- the quadratic kernel with the four viscosities (constant second derivative: Eqs. (8)-(9) unsuitable);
- coarse resolution at high Re.
quick: square 8 D, D/dx 10 (coarse panel: D/dx 8 and 12), t_end 15 (the paper's failures came early).
"""
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="stability", section="beyond", title="Stability map", parameter="alpha", base=PAPER_BASE,
    sweeps=(
        {"alpha": [0.9, 1.0, 1.1], "beta": [0.0, 0.07]},
        {"lam": [5.0, 10.0], "eos": ["ideal_gas", "linear", "background"]},
        {"kernel": ["quadratic"], "viscosity": ["morris", "shao_lo", "takeda", "incompressible"]},
        {"resolution": [10, 20], "re": [200.0, 500.0]},
    ),
    quick=dict(resolution=10, t_end=15.0),
    quick_sweeps=(
        {"alpha": [0.9, 1.0, 1.1], "beta": [0.0, 0.07]},
        {"lam": [5.0, 10.0], "eos": ["ideal_gas", "linear", "background"]},
        {"kernel": ["quadratic"], "viscosity": ["morris", "shao_lo", "takeda", "incompressible"]},
        {"resolution": [8, 12], "re": [200.0, 500.0]},
    ),
)
