"""Artefacts: the paper's tables and figures, the speed-accuracy chart and the stability map.

    python -m sphstudy.report table1 --fidelity quick
    python -m sphstudy.report all --fidelity quick

Each artefact runs what is missing of its studies through the same run-or-skip task as the
sweeps (finished runs are reused through their hash), collects the study's runs into one dataset,
and writes Markdown + CSV tables (with the paper's value and the relative difference beside ours)
or PNG figures under ``results/report/<fidelity>/``.

This module names what other code imports from the package: ``context`` (the runs one invocation
reads), ``analysis`` (the reductions), ``tables``, ``figures``, ``paper`` (the paper's values and
statements), ``artefacts`` (``build``) and ``__main__`` (the command line).
"""
from __future__ import annotations

from ..cdplot import plot_cd
from .ablation import ablation_frame, ablation_label
from .analysis import (
    COMMON_WINDOW,
    GEOMETRY,
    METHOD,
    boundary_frame,
    convergence_frame,
    failure_class,
    geometry_references,
    how_it_ended,
    method_variant,
    pareto_frame,
    relative_difference,
    richardson,
    run_series,
    scheme_label_of,
    stability_frame,
    table1_frame,
    table2_frame,
    table3_frame,
    window_means,
    with_window_means,
)
from .artefacts import BUILDERS, build
from .context import (
    ARTEFACT_STUDIES,
    ARTEFACTS,
    FIGURE_STUDY,
    ReportContext,
    ensure_runs,
    parse_override,
    with_overrides,
)
from .paper import fidelity_note, paper_expectation, reference_table
from .tables import cheapest_within, write_table


def main(argv=None) -> int:
    """The command line, ``python -m sphstudy.report`` (sphstudy.report.__main__); returns the exit status."""
    from .__main__ import main as command_line

    return command_line(argv)


__all__ = ["ARTEFACTS", "ARTEFACT_STUDIES", "BUILDERS", "COMMON_WINDOW", "FIGURE_STUDY", "GEOMETRY", "METHOD",
           "ReportContext", "ablation_frame", "ablation_label", "boundary_frame", "build", "cheapest_within",
           "convergence_frame", "ensure_runs", "failure_class", "fidelity_note", "geometry_references",
           "how_it_ended", "main", "method_variant", "paper_expectation", "pareto_frame", "parse_override", "plot_cd",
           "reference_table", "relative_difference", "richardson", "run_series", "scheme_label_of", "stability_frame",
           "table1_frame", "table2_frame", "table3_frame", "window_means", "with_overrides", "with_window_means",
           "write_table"]
