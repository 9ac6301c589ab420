"""Stage 6, paper Section 4.2.6 (Table 2, Fig. 9): domain shape and size, and a shifted cylinder.

Square sides 5-26 D at Re 60 (D/dx 30, Takeda viscosity); square and rectangle (L = 2W) of
length 16 D at Re 60 (D/dx 30) and Re 200 (D/dx 60); the rectangle at Re 200 with the
cylinder shifted 5.5 D upstream.
quick: D/dx 12 everywhere (Re 200 included, which is far from resolved there: the trend with
side length is what quick keeps), squares 5-16 D, t_end 30, and the Morris viscosity instead of
Takeda's: with Takeda at D/dx 10, 5 of the 8 quick runs went unstable (clumping or density by
t* 2-25, measured) and at D/dx 12 the Takeda base run failed at t* 16.7, while Morris
at D/dx 12 ran to t* 30 (Table 1 quick).
"""
from sphstudy.studies import PAPER_BASE, Study

BASE = dict(PAPER_BASE, viscosity="takeda")

STUDY = Study(
    name="domain", section="4.2.6", title="Domain shape and size", parameter="side", base=BASE,
    sweeps=(
        {"side": [5.0, 8.0, 11.0, 16.0, 21.0, 26.0]},
        {"domain": ["rectangle"], "side": [16.0]},
        {"case": [dict(re=200.0, resolution=60, domain="square", side=16.0),
                  dict(re=200.0, resolution=60, domain="rectangle", side=16.0),
                  dict(re=200.0, resolution=60, domain="rectangle", side=16.0, shift=5.5)]},
    ),
    quick=dict(resolution=12, t_end=30.0, viscosity="morris"),
    quick_sweeps=(
        {"side": [5.0, 8.0, 11.0, 16.0]},
        {"domain": ["rectangle"], "side": [16.0]},
        {"case": [dict(re=200.0, domain="square", side=16.0),
                  dict(re=200.0, domain="rectangle", side=16.0),
                  dict(re=200.0, domain="rectangle", side=16.0, shift=5.5)]},
    ),
    ci_sweeps=({"side": [5.0, 6.0]},),
)
