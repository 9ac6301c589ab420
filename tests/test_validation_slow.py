"""The paper's base case (Section 4.2.1, Table 1) end to end: tens of minutes on 2 cores.

    python -m pytest -m slow tests/test_validation_slow.py

Acceptance check of the cylinder issue: Re 60, square 8D, D/dx 30, quintic spline h = 1.1 dx,
Morris viscosity, P0 = 0.07 Cs^2 rho0, Cs = 10 U.  The paper reports Cd = 1.79 and a viscous Cd
of 0.52.  This test compares with those numbers; where it fails, the resolution study of
``studies/validation.py`` (D/dx 20, 30, 45) says where the result converges.
"""
import math

import pytest

from sphstudy.config import derive
from sphstudy.run import run_case

pytestmark = pytest.mark.slow


def test_base_case_against_table1():
    case = derive(dict(re=60, domain="square", side=8, resolution=30, kernel="quintic", alpha=1.1,
                       viscosity="morris", eos="background", beta=0.07, lam=10, t_end=30))
    result = run_case(case)
    assert result.status == "ok", result.reason
    s = result.series
    # the plateau: Cd(t) settles by t* ~ 14 (measured), the lift stays irregular (no whole-period rule)
    plateau = s["t"] > 14.0
    cd = float(s["cd"][plateau].mean())
    cd_viscous = float(s["cd_viscous"][plateau].mean())
    assert math.isfinite(cd)
    assert cd == pytest.approx(1.79, rel=0.05)
    assert cd_viscous == pytest.approx(0.52, rel=0.10)
