"""Beyond the paper: the channel's Re 20 case (Schaefer & Turek 1996, 2D-1) on a dual-convergence ladder.

The channel study refines D/dx at a fixed h/dx, which leaves SPH's particle-discretisation error in place
(Quinlan, Basa & Lastiwka 2006). Here h/dx grows as (D/dx / 10)^(1/2) from 1.3 at D/dx 10, so h falls as
dx^(1/2) and the neighbour count grows (sphstudy.studies.dual_ladder): h/dx 1.3, 1.59, 1.84, 2.25 at D/dx 10, 15,
20, 30. The modern scheme from a packed start, as the channel study's Re 20 runs. `report channel_dual`.
quick: D/dx 10, 15, 20, t_end 40.  paper fidelity: D/dx 10, 15, 20, 30, t_end 80.
"""
import importlib.util
from pathlib import Path

from sphstudy.studies import Study, dual_ladder

# the channel study's base and packed start, read from its file (study files are loaded by path, not as a package)
_spec = importlib.util.spec_from_file_location("sphstudy_studies_channel_base", Path(__file__).with_name("channel.py"))
_channel = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_channel)
DUAL = dict(_channel.BASE, re=20.0, **_channel.PACKED)

STUDY = Study(
    name="channel_dual", section="beyond", title="Cylinder in a channel, dual-convergence ladder",
    parameter="resolution", base=dict(DUAL, t_end=80.0),
    sweeps=({"case": dual_ladder([10, 15, 20, 30], 1.3)},),
    quick=dict(t_end=40.0),
    quick_sweeps=({"case": dual_ladder([10, 15, 20], 1.3)},),
    ci_sweeps=({"case": dual_ladder([8, 10], 1.3)},),
)
