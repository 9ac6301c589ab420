"""Stage 8, paper Section 4.2.8 (Table 3, Figs. 11-12): Reynolds number 1-500.

Calibrated model; for each Re a ladder of D/dx, from which Table 3 (the smallest D/dx whose steady
Cd differs from the next finer one by less than 2 %) is computed.  Re 500 uses the rectangle,
as in the paper.  Field snapshots for Fig. 12 are kept at the end of each run.
quick: square 8 D (rectangle 16 D for Re 500), ladder D/dx 8, 12, 16, Re 5-200, t_end 30.
"""
from sphstudy.studies import PAPER_CALIBRATED, Study

LADDER = [10, 20, 30, 40, 60, 80]

STUDY = Study(
    name="reynolds", section="4.2.8", title="Reynolds number", parameter="re", base=PAPER_CALIBRATED,
    sweeps=(
        {"re": [1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 200.0], "resolution": LADDER},
        {"re": [500.0], "domain": ["rectangle"], "side": [16.0], "resolution": LADDER},
    ),
    quick=dict(side=8.0, t_end=30.0),
    quick_sweeps=({"re": [5.0, 20.0, 60.0, 200.0], "resolution": [8, 12, 16]},),
    ci_sweeps=({"re": [20.0, 60.0], "resolution": [8]},),
)
