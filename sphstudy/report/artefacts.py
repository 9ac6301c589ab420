"""Artefacts: each artefact as the figures and tables it is made of, and ``build`` to write them."""
from __future__ import annotations

import time
from functools import partial
from pathlib import Path

from ..studies import FIDELITIES
from . import figures, tables
from .ablation import ablation
from .analysis import COMMON_WINDOW
from .channel import channel
from .context import ARTEFACTS, FIGURE_STUDY, ReportContext


def table1_convergence(ctx: ReportContext, window=COMMON_WINDOW) -> list[Path]:
    """Beyond Table 1: the convergence and extrapolation tables, then the figure of both against the paper's."""
    return tables.table1_convergence(ctx, window) + figures.convergence_figure(ctx, window)


def pareto(ctx: ReportContext, studies=None, also=()) -> list[Path]:
    """Speed against accuracy: the chart (when some run has a reference), then the table; ``also``: the
    contexts of other schemes whose runs join ``ctx``'s."""
    return figures.pareto_chart(ctx, studies, also) + tables.pareto(ctx, studies, also)


def stability(ctx: ReportContext) -> list[Path]:
    """The stability map, then its table."""
    return figures.stability_map(ctx) + tables.stability(ctx)


def boundary(ctx: ReportContext) -> list[Path]:
    """The wall- and outlet-density study: Cd(t*), then its table."""
    return figures.cd_history_figure(ctx, "boundary") + tables.boundary(ctx)


BUILDERS = {"table1": tables.table1, "table1_convergence": table1_convergence, "table2": tables.table2,
            "table3": tables.table3, "fig1": figures.fig1, "fig11": figures.fig11, "fig12": figures.fig12,
            "pareto": pareto, "stability": stability,
            **{k: partial(figures.cd_history_figure, name=k) for k in FIGURE_STUDY},
            "boundary": boundary, "ablation": ablation, "channel": channel,
            "channel_dual": partial(channel, study="channel_dual")}


def build(artefact: str, fidelity: str, root: Path, out: Path | None = None, studies=None, *,
          run_missing: bool = True, overrides: dict | None = None, reference_file: str | None = None) -> list[Path]:
    """Write one artefact (or ``all``) under ``out`` (default ROOT/report/FIDELITY) and return the paths.

    ``studies`` limits the Pareto chart to those studies; ``run_missing``, ``overrides`` and
    ``reference_file`` are those of ``ReportContext``.  One context serves every artefact, so the run
    folders are collected once."""
    if artefact not in ARTEFACTS and artefact != "all":
        raise ValueError(f"artefact={artefact!r} is not known; allowed: {', '.join(ARTEFACTS)}, all")
    if fidelity not in FIDELITIES:
        raise ValueError(f"fidelity={fidelity!r} is not known; allowed: {', '.join(FIDELITIES)}")
    out = Path(out) if out else Path(root) / "report" / fidelity
    ctx = ReportContext(Path(root), fidelity, out, run_missing=run_missing, overrides=dict(overrides or {}),
                        reference_file=reference_file)
    names = ARTEFACTS if artefact == "all" else (artefact,)
    written = []
    for name in names:
        t0 = time.perf_counter()
        if name == "pareto" and studies:
            paths = pareto(ctx, studies=studies)
        else:
            paths = BUILDERS[name](ctx)
        written += paths
        print(f"sphstudy.report: {name} ({fidelity}) -> {', '.join(str(p) for p in paths)} "
              f"[{time.perf_counter() - t0:.1f} s]", flush=True)
    return written
