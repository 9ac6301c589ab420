"""Studies: named sets of runs (sweeps) at a chosen fidelity, defined in the top-level ``studies/`` folder.

A study is three verbs kept apart: ``cases`` defines the runs, the sweep machinery runs them
(finished runs are reused through the run hash), and a reduction in ``sphstudy.report`` turns the
study's summary table into the paper's artefacts.

Fidelities: ``paper`` is the paper's exact parameters; ``quick`` is coarser and smaller, chosen so
a whole study runs in minutes on 2 cores while keeping the trend (each study file says what it
changes); ``ci`` is a tiny case so the test suite exercises every study.
"""
from __future__ import annotations

import importlib.util
import itertools
import os
from dataclasses import dataclass, field
from pathlib import Path

FIDELITIES = ("ci", "quick", "paper")

#: the paper's base setup (Section 4.2) and calibrated model (Sections 4.2.1-4.2.7)
PAPER_BASE = dict(re=60.0, domain="square", side=8.0, shift=0.0, resolution=30, kernel="quintic", alpha=1.1,
                  viscosity="morris", eos="background", beta=0.07, lam=10.0, t_end=60.0)
PAPER_CALIBRATED = dict(PAPER_BASE, viscosity="takeda", side=16.0)

def dual_ladder(resolutions, alpha: float, exponent: float = 0.5) -> list[dict]:
    """The rungs of a dual-convergence ladder: h/dx grows as (D/dx / D/dx_0)^exponent from ``alpha`` at the first
    resolution, so that h = alpha dx -> 0 while the neighbour count, (h/dx)^2, grows without bound (Quinlan, Basa
    & Lastiwka 2006; Zhu, Hernquist & Li 2015: at a fixed h/dx the particle-discretisation error stays).
    0 < exponent < 1; 0.5 takes h as dx^(1/2)."""
    if not 0.0 < exponent < 1.0:
        raise ValueError(f"exponent={exponent} must lie in (0, 1): h must fall and the neighbour count grow")
    r0 = resolutions[0]
    return [{"resolution": r, "alpha": round(alpha * (r / r0) ** exponent, 3)} for r in resolutions]


#: a tiny case every study can shrink to in the test suite (seconds)
CI_CASE = dict(resolution=8, side=5.0, t_end=0.3)


@dataclass(frozen=True)
class Study:
    """A union of product sweeps over a base configuration, at three fidelities."""

    name: str
    section: str
    title: str
    parameter: str  # the parameter the study is about (x axis / legend of its figure)
    base: dict
    sweeps: tuple  # of dicts {param: [values]}; the study is the union of their products
    quick: dict = field(default_factory=dict)  # overrides of the base at quick fidelity
    quick_sweeps: tuple | None = None  # replaces ``sweeps`` at quick fidelity
    ci_sweeps: tuple | None = None  # replaces ``sweeps`` at ci fidelity (default: first 2 values of the first sweep)
    notes: str = ""

    def cases(self, fidelity: str) -> list[dict]:
        """Every run config of the study at a fidelity, in a stable order, without duplicates."""
        out, seen = [], set()
        for cfg, _ in self.swept_cases(fidelity):
            key = case_key(cfg)
            if key not in seen:
                seen.add(key)
                out.append(cfg)
        return out

    def swept_cases(self, fidelity: str) -> list[tuple[dict, frozenset]]:
        """(config, the parameters its sweep set) of every product of every sweep at a fidelity, in order and with
        the duplicates across sweeps kept: the same config may be one sweep's varied beta and another's base beta,
        which an override of the scheme treats apart (sphstudy.report.context.apply_overrides).  A sweep's key
        whose values are whole groups of parameters (the ablation's variants) sets the groups' keys."""
        if fidelity not in FIDELITIES:
            raise ValueError(f"fidelity={fidelity!r} is not known; allowed: {', '.join(FIDELITIES)}")
        base = dict(self.base)
        sweeps = self.sweeps
        if fidelity in ("quick", "ci"):
            base.update(self.quick)
            if self.quick_sweeps is not None:
                sweeps = self.quick_sweeps
        if fidelity == "ci":
            base.update(CI_CASE)
            if self.ci_sweeps is not None:
                sweeps = self.ci_sweeps
            else:
                first = sweeps[0]
                key = next(iter(first))
                sweeps = ({key: list(first[key])[:2]},)
        out = []
        for sweep in sweeps:
            keys = list(sweep)
            for values in itertools.product(*(sweep[k] for k in keys)):
                cfg, swept = dict(base), set()
                for k, v in zip(keys, values, strict=True):
                    if isinstance(v, dict):
                        cfg.update(v)
                        swept.update(v)
                    else:
                        cfg[k] = v
                        swept.add(k)
                out.append((cfg, frozenset(swept)))
        return out


def case_key(cfg: dict) -> tuple:
    """A hashable key of a run config (two configs with the same key are one run)."""
    return tuple(sorted((k, repr(v)) for k, v in cfg.items()))


#: folders of a user's own study files, separated by os.pathsep, loaded after the package's
STUDY_PATH_ENV = "SPHSTUDY_STUDY_PATH"


def studies_dir() -> Path:
    return Path(__file__).resolve().parents[1] / "studies"


def study_dirs() -> list[Path]:
    """The package's ``studies/`` and the folders named by SPHSTUDY_STUDY_PATH, in that order."""
    extra = [Path(p) for p in os.environ.get(STUDY_PATH_ENV, "").split(os.pathsep) if p]
    return [studies_dir(), *extra]


def load_studies() -> dict[str, Study]:
    """Every ``STUDY`` defined in ``*.py`` of the study folders (``study_dirs``), by name; a user's study
    may not take the name of another."""
    found, where = {}, {}
    for folder in study_dirs():
        for path in sorted(Path(folder).glob("*.py")):
            if path.name.startswith("_"):
                continue
            spec = importlib.util.spec_from_file_location(f"sphstudy_studies_{path.stem}", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            study = getattr(module, "STUDY", None)
            if isinstance(study, Study):
                if study.name in found:
                    raise ValueError(f"study name {study.name!r} of {path} is taken by {where[study.name]}")
                found[study.name], where[study.name] = study, path
    return found
