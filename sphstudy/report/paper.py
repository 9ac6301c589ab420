"""The paper's values and statements: its reference tables, what it reports or predicts for each
configuration of the stability study, and how a study's fidelity departs from the paper's setup."""
from __future__ import annotations

from importlib import resources

#: the viscosity formulas of the paper's Table 1, in its order (Section 4.2.3)
VISCOSITIES = ("morris", "shao_lo", "takeda", "incompressible")

#: the target Cd at Re 60 against which the paper compares its Table 2 (Anderson 2007)
TARGET_CD_RE60 = 1.41


def reference_table(name: str):
    """The packaged reference CSV (``paper_values`` or ``cd_reference``) as a DataFrame."""
    import pandas as pd

    with resources.files("sphstudy.data").joinpath(f"{name}.csv").open() as fh:
        return pd.read_csv(fh)


def paper_table(item: str):
    """The rows of one item of ``paper_values.csv`` ('table1', 'table2', 'table3', 'shape', 'shift')."""
    return reference_table("paper_values").query(f"item == {item!r}")


def paper_expectation(row) -> str:
    """What the paper reports, or what its text predicts, for a configuration of the stability study."""
    if row.kernel == "quadratic":
        if row.viscosity in ("takeda", "incompressible"):
            return "constant second derivative: unsuitable for Eqs. (8)-(9) (Section 3); the paper did not run it"
        return "not used past Section 4.2.1 (Fig. 4 only)"
    if row.eos == "ideal_gas":
        return "no clustering, but very small time steps from local high pressure (Section 2.1)"
    if row.eos == "linear":
        return "clustering from negative pressure in the wake (Section 2.1)"
    if row.beta == 0:
        return "P0 = 0: tensile instability expected (Section 2.1); Fig. 7: every beta > 0 reached the same Cd"
    if row.alpha in (0.9, 1.0):
        return f"highly unstable, ended early (Cd {1.46 if row.alpha == 0.9 else 1.59} before it ended, Section 4.2.2)"
    if row.lam == 5:
        return "lam 5-20 all reached the same Cd (Section 4.2.5)"
    if row.re >= 200:
        need = 60 if row.re < 500 else 80
        return f"Table 3: Cd resolution-independent from D/dx {need} at Re {row.re:g}; low resolutions noisy (4.2.7)"
    return "stable (the paper's base setup)"


def fidelity_note(study, fidelity: str) -> str:
    """The sentence under a table that names its study (a ``sphstudy.studies.Study``), the paper's
    section and, below paper fidelity, what the study changes from the paper's setup."""
    doc = f"Study `{study.name}` (paper Section {study.section}) at `{fidelity}` fidelity."
    if fidelity == "quick":
        doc += f" Changes from the paper's setup: {study.quick}."
    elif fidelity == "ci":
        from ..studies import CI_CASE

        doc += f" Changes from the paper's setup: {dict(study.quick, **CI_CASE)} (a tiny case for the tests)."
    return doc
