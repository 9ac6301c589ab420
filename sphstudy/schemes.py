"""The two scheme bundles (``scheme=paper``, ``scheme=modern``) and the label of a run's method.

A scheme is a set of slot values (sphstudy.registry.SCHEME_SLOTS) plus the numerical settings the
pieces need; every slot stays a parameter of its own, so ``scheme=modern wall=paper`` is the modern
scheme with the paper's wall, and an ablation is one sweep.  The Hydra group ``conf/scheme/`` is
generated from ``BUNDLES`` (``write_scheme_group``), so the two cannot drift apart.
"""
from __future__ import annotations

from pathlib import Path

from .registry import SCHEME_SLOTS

#: slot values, the background pressure and the nested settings of each bundle.  The modern bundle returns
#: c_visc to the paper's Eq. (15) coefficient 0.125: the kick-drift-kick step is stable for the viscous damping
#: there (lambda dt ~ 0.7 against its limit 4), where modified Verlet with Euler resets needed 0.025.  Its
#: delta-SPH term is Antuono et al.'s renormalised form: the Molteni-Colagrossi form put +0.27 on the
#: rest-pressure share of Cd at D/dx 12 (docs/schemes.md), the renormalised one -0.09 to +0.02.  It keeps the
#: particles ordered with the delta+-SPH shift and so needs no background pressure (beta 0): with beta 0.07 the
#: shift let plane Poiseuille flow in the channel run 2.9 % fast and lose 2.1 % of its fluid by t* 12, with beta 0
#: 0.7 % and +0.3 %, and beta put the rest pressure into the drag (docs/numerics.md).  The shift goes less its kernel
#: average (numerics.shift_mean=removed): the plain shift's smooth drift sucked fluid through the boundary layer,
#: which put refined runs 0.9-3 % below uniform ones; less its mean, within 0.3 % (docs/numerics.md).
BUNDLES = {
    "paper": {"wall": "paper", "open_boundary": "paper", "density": "paper", "integrator": "paper",
              "start": "impulsive", "regularisation": "none", "beta": 0.07, "numerics": {}},
    "modern": {"wall": "adami", "open_boundary": "characteristic", "density": "delta", "integrator": "kdk",
               "start": "ramp", "regularisation": "shift", "beta": 0.0,
               "numerics": {"c_visc": 0.125, "delta_form": "antuono", "shift_mean": "removed"}},
}


def scheme_label(config: dict) -> str:
    """'paper' or 'modern' where a run's slots and the bundle's settings are those of one bundle, else
    the nearer bundle with the pieces set away from it, e.g. 'modern-wall' (the modern scheme with the
    paper's wall) or 'paper+density' (the paper's scheme with delta-SPH); a piece set to a value of neither
    bundle carries it, e.g. 'modern-regularisation=tvf'."""
    def value(slot):
        return config.get(slot, BUNDLES["paper"][slot])

    def distance(name):
        return [slot for slot in SCHEME_SLOTS if value(slot) != BUNDLES[name][slot]]

    def piece(slot):
        ours = {BUNDLES["paper"][slot], BUNDLES["modern"][slot]}
        return slot if value(slot) in ours else f"{slot}={value(slot)}"

    off_paper, off_modern = distance("paper"), distance("modern")
    if not off_paper:
        return "paper"
    if not off_modern:
        return "modern"
    if len(off_modern) < len(off_paper):
        return "modern-" + "-".join(piece(slot) for slot in off_modern)
    return "paper+" + "+".join(piece(slot) for slot in off_paper)


#: the pieces an ablation switches one at a time: the scheme slots and the background pressure beta
ABLATION_PIECES = ("wall", "open_boundary", "density", "integrator", "start", "regularisation", "beta")


def ablation_variant(scheme: str, flip: str | None = None) -> dict:
    """The slot values of bundle ``scheme`` with the piece ``flip`` taken from the other bundle, and the settings
    the pieces need: kick-drift-kick runs at Eq. (15)'s c_visc 0.125, modified Verlet at 0.025 (its leapfrog is
    unstable for the viscous term at 0.125); delta-SPH takes the renormalised form (Antuono et al. 2010) with
    kick-drift-kick, whose density pass gives its gradients, and the Molteni-Colagrossi one with modified
    Verlet; a shift goes less its mean wherever it runs (the modern bundle's)."""
    other = "paper" if scheme == "modern" else "modern"
    chosen = {piece: BUNDLES[scheme][piece] for piece in ABLATION_PIECES}
    integrator_from = scheme
    if flip is not None:
        chosen[flip] = BUNDLES[other][flip]
        if flip == "integrator":
            integrator_from = other
    kdk = BUNDLES[integrator_from]["integrator"] == "kdk"
    form = "antuono" if kdk and chosen["density"] == "delta" else "molteni"
    numerics = dict(c_visc=0.125 if kdk else 0.025, delta_form=form)
    if scheme == "modern" or chosen["regularisation"] == "shift":
        numerics["shift_mean"] = BUNDLES["modern"]["numerics"]["shift_mean"]
    return dict(chosen, numerics=numerics)


def ablation_variants() -> list[dict]:
    """Both bundles, then the paper's with each piece from the modern one, then the modern one with each piece
    from the paper's (``ablation_variant``)."""
    return ([ablation_variant("paper"), ablation_variant("modern")]
            + [ablation_variant("paper", piece) for piece in ABLATION_PIECES]
            + [ablation_variant("modern", piece) for piece in ABLATION_PIECES])


def scheme_group_text(name: str) -> str:
    """The text of ``conf/scheme/<name>.yaml``."""
    bundle = BUNDLES[name]
    lines = ["# @package _global_",
             f"# generated from sphstudy.schemes.BUNDLES[{name!r}] by sphstudy.schemes.write_scheme_group(); "
             "do not edit"]
    for slot in SCHEME_SLOTS:
        lines.append(f"{slot}: {bundle[slot]}")
    lines.append(f"beta: {bundle['beta']}")
    if bundle["numerics"]:
        lines.append("numerics:")
        lines.extend(f"  {key}: {value}" for key, value in bundle["numerics"].items())
    return "\n".join(lines) + "\n"


def write_scheme_group(conf_root: Path) -> list[Path]:
    """(Re)write ``conf/scheme/*.yaml`` from BUNDLES."""
    group = Path(conf_root) / "scheme"
    group.mkdir(parents=True, exist_ok=True)
    written = []
    for name in BUNDLES:
        path = group / f"{name}.yaml"
        text = scheme_group_text(name)
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written
