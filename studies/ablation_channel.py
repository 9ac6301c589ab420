"""Beyond the paper: the ablation on the channel benchmark's steady case 2D-1 (Schaefer & Turek 1996, Re 20),
where the drag has an answer to be judged against (5.58).

The channel's 2D-1 run (studies/channel.py: h/dx 1.3, a packed start, the steady rule waiting for the front-back
pressure difference too) under both bundles, and under each with one piece from the other
(sphstudy.schemes.ablation_variants, as studies/ablation.py on the base case).  The packed start stays under
every variant: it is the channel's practice, not a piece of a bundle.  `report ablation` reduces it beside the
base case's ablation, with the benchmark's Cd as the reference and the cheapest run within 1 % of it named.
quick: D/dx 10.  paper fidelity: D/dx 20.
"""
from sphstudy.schemes import ablation_variants
from sphstudy.studies import Study

PROBES = [[-0.5, 0.0], [0.5, 0.0]]
#: studies/channel.py's 2D-1 case at h/dx 1.3 (its cheapest rung within 1 % of the benchmark, docs/channel.md)
BASE = dict(scene="channel", kernel="quintic", alpha=1.3, viscosity="morris", eos="background", lam=10.0,
            probes=PROBES, re=20.0, resolution=20, t_end=80.0, steady=dict(dp_probes=True))


def channel_variant(variant: dict) -> dict:
    """An ablation variant with the channel's packed start added to its numerical settings."""
    return dict(variant, numerics=dict(variant["numerics"], fluid_start="relaxed"))


VARIANTS = [channel_variant(v) for v in ablation_variants()]

STUDY = Study(
    name="ablation_channel", section="beyond", title="The modern scheme piece by piece on 2D-1",
    parameter="resolution", base=BASE, sweeps=({"resolution": [20], "case": VARIANTS},),
    quick_sweeps=({"resolution": [10], "case": VARIANTS},),
    ci_sweeps=({"case": VARIANTS[:2]},),
)
