"""Beyond the paper: what each piece of the modern scheme costs and buys, one piece at a time.

The base case (Section 4.2.1: Re 60, square 8D, quintic, alpha 1.1, Morris, beta 0.07, lam 10) under the
paper's scheme with each modern piece switched on alone, and under the modern scheme with each piece
switched off alone (sphstudy.schemes; the pieces: wall, open_boundary, density, integrator, start,
regularisation, and the background pressure beta).  A
piece carries the time-step coefficient it needs: kick-drift-kick runs at Eq. (15)'s c_visc 0.125, modified
Verlet at 0.025 (its leapfrog is unstable for the viscous term at 0.125); delta-SPH takes the renormalised
form with kick-drift-kick and the Molteni-Colagrossi one with modified Verlet.  The reduction (`report
ablation`) gives Cd, the largest density error after t* 2, the drift of the fluid count, the
rest-pressure share of the pressure drag and the cost (particle-steps, core-seconds).
paper: D/dx 20 and 30, t_end 60.  quick: D/dx 12, t_end 20.
"""
from sphstudy.schemes import BUNDLES
from sphstudy.studies import PAPER_BASE, Study

#: the bundles' pieces: the scheme slots and the background pressure beta (the modern bundle's 0, the paper's 0.07)
PIECES = ("wall", "open_boundary", "density", "integrator", "start", "regularisation", "beta")


def variant(scheme: str, flip: str | None = None) -> dict:
    """The slot values of ``scheme`` with the piece ``flip`` taken from the other bundle (its time-step
    coefficient with it)."""
    other = "paper" if scheme == "modern" else "modern"
    chosen = {piece: BUNDLES[scheme][piece] for piece in PIECES}
    integrator_from = scheme
    if flip is not None:
        chosen[flip] = BUNDLES[other][flip]
        if flip == "integrator":
            integrator_from = other
    kdk = BUNDLES[integrator_from]["integrator"] == "kdk"
    # the renormalised delta-SPH takes its gradients from kick-drift-kick's density pass
    form = "antuono" if kdk and chosen["density"] == "delta" else "molteni"
    numerics = dict(c_visc=0.125 if kdk else 0.025, delta_form=form)
    if scheme == "modern" or chosen["regularisation"] == "shift":  # the modern shift is less its mean, wherever it goes
        numerics["shift_mean"] = BUNDLES["modern"]["numerics"]["shift_mean"]
    return dict(chosen, numerics=numerics)


VARIANTS = [variant("paper"), variant("modern")]
VARIANTS += [variant("paper", piece) for piece in PIECES] + [variant("modern", piece) for piece in PIECES]

STUDY = Study(
    name="ablation", section="beyond", title="The modern scheme piece by piece", parameter="resolution",
    base=PAPER_BASE, sweeps=({"resolution": [20, 30], "case": VARIANTS},),
    quick=dict(t_end=20.0),
    quick_sweeps=({"resolution": [12], "case": VARIANTS},),
    ci_sweeps=({"case": VARIANTS[:2]},),
)
