"""Stage 2, paper Section 4.2.2 (Fig. 5): the smoothing length h = alpha dx, alpha 0.9-1.3.

The paper's runs at alpha 0.9 and 1.0 ended early (unstable); those are kept as data.
quick: D/dx 12 instead of 30, t_end 30.
"""
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="alpha", section="4.2.2", title="Smoothing length", parameter="alpha", base=PAPER_BASE,
    sweeps=({"alpha": [0.9, 1.0, 1.1, 1.2, 1.3]},),
    quick=dict(resolution=12, t_end=30.0),
)
