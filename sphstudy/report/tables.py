"""Tables: each table artefact reduced from its study's runs and written as Markdown (with the table's
note) and CSV under the report folder."""
from __future__ import annotations

import math
from pathlib import Path

from .analysis import (
    COMMON_WINDOW,
    boundary_frame,
    convergence_frame,
    pareto_frame,
    stability_frame,
    table1_frame,
    table2_frame,
    table3_frame,
    with_window_means,
)
from .context import ARTEFACT_STUDIES, ReportContext, combined_frame
from .paper import fidelity_note

#: Markdown headers of the columns whose generic form (``human_header``) would not say what they are
HEADERS = {"cd_uncertainty": "Cd spread of window means", "strouhal": "St", "t_stop": "t* at stop",
           "t_fail": "t* at failure", "wall_s": "wall s", "particle_steps": "particle-steps",
           "resolution": "D/dx", "re": "Re", "ended": "how it ended", "dp": "dp / (rho U^2)"}


def human_header(column: str) -> str:
    """The Markdown header of a column: ``cd_viscous_diff_%`` -> 'Cd viscous diff %', ``cl_max`` -> 'Cl max'."""
    if column in HEADERS:
        return HEADERS[column]
    words = column.replace("_%", " %").split("_")
    names = {"cd": "Cd", "cl": "Cl", "cdv": "Cd viscous", "st": "St"}
    return " ".join(names.get(w, w) for w in words)


def write_table(df, out: Path, title: str, note: str = "") -> Path:
    """``out``.csv (every column under its machine name, full precision) and ``out``.md (title, note, human
    headers, one row per CSV row, numbers to 3 significant digits); returns the Markdown path."""
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out.with_suffix(".csv"), index=False)
    lines = [f"# {title}", ""]
    if note:
        lines += [note, ""]
    cols = list(df.columns)
    lines.append("| " + " | ".join(human_header(c) for c in cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            if isinstance(v, float):
                cells.append(f"{v:.3g}" if math.isfinite(v) else "")
            else:
                cells.append("" if v is None else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    return out.with_suffix(".md")


def _note(ctx: ReportContext, study_name: str) -> str:
    return fidelity_note(ctx.studies[study_name], ctx.fidelity)


def table1(ctx: ReportContext) -> list[Path]:
    """Paper Table 1: total and viscous Cd for each viscosity formula (Section 4.2.3)."""
    _, df = ctx.study_frame(["viscosity"])
    return [write_table(table1_frame(df), ctx.out / "table1", f"Table 1 ({ctx.fidelity} fidelity)",
                        _note(ctx, "viscosity"))]


def table2(ctx: ReportContext) -> list[Path]:
    """Paper Table 2: Cd against the side of the square domain (Section 4.2.6), plus shape and shift."""
    _, df = ctx.study_frame(["domain"])
    return [write_table(table2_frame(df), ctx.out / "table2", f"Table 2 ({ctx.fidelity} fidelity)",
                        _note(ctx, "domain") + " 'diff_vs_1.41' is against the paper's target (Anderson 2007).")]


def table3(ctx: ReportContext, tol=0.02) -> list[Path]:
    """Paper Table 3 (Section 4.2.7): the resolution at which Cd stops changing, for each Re."""
    _, df = ctx.study_frame(["reynolds"])
    frame = table3_frame(df, tol, ctx.ladders("reynolds"))
    return [write_table(frame, ctx.out / "table3", f"Table 3 ({ctx.fidelity} fidelity)",
                        _note(ctx, "reynolds")
                        + f" Smallest D/dx whose Cd is within {100 * tol:g}% of the next finer one;"
                        " NaN: not converged on this ladder.")]


def table1_convergence(ctx: ReportContext, window=COMMON_WINDOW) -> list[Path]:
    """Beyond Table 1: each viscosity formula's Cd against D/dx over one common t* window, the change
    per refinement, and the Richardson-extrapolated value."""
    ds, df = ctx.study_frame(["viscosity_resolution"])
    rows, extrapolated = convergence_frame(with_window_means(ds, df, window))
    note = (_note(ctx, "viscosity_resolution")
            + f" Window means over t* {window[0]:g}-{window[1]:g} (NaN: the run ended before t* {window[1]:g});"
            " cd_steady is the steady Cd where a steady rule held, cd_before_fail the mean over the 4 t* before"
            " an instability.")
    return [write_table(rows, ctx.out / "table1_convergence", f"Table 1 against resolution ({ctx.fidelity})", note),
            write_table(extrapolated, ctx.out / "table1_extrapolated",
                        f"Table 1, Richardson extrapolation of the window Cd ({ctx.fidelity})",
                        "Observed order and extrapolated value from the three finest rungs (Roache 1998);"
                        " NaN where the three are not monotone or the order is outside 0.5-6.")]


def pareto(ctx: ReportContext, studies=None, also=()) -> list[Path]:
    """Beyond the paper: every finished run's cost against its Cd error, and whether it is on the front; the
    runs of the contexts in ``also`` join ``ctx``'s (``figures.pareto_chart``)."""
    df = combined_frame((ctx, *also), studies or ARTEFACT_STUDIES["pareto"])
    frame = pareto_frame(df, ctx.reference())
    title = f"Speed against accuracy ({ctx.fidelity})"
    if frame.empty:
        return [write_table(frame, ctx.out / "pareto", title,
                            "No run has a reference of its geometry (a --reference table, or a ladder of three or "
                            "more resolutions of one method).")]
    front = frame.pareto.to_numpy(dtype=bool)
    frame["front_no"] = [float("nan")] * len(frame)
    frame.loc[front, "front_no"] = range(1, int(front.sum()) + 1)  # the numbers at the chart's front points
    return [write_table(frame, ctx.out / "pareto", title,
                        "Reference: the Cd of the run's own geometry (Re, domain, side, shift): a --reference table, "
                        "else from that geometry's finest ladder of three or more resolutions: its Richardson limit "
                        "where the extrapolation stays within twice the last change, else its finest rung where the "
                        "last two changes are below 1 %; runs of a geometry with neither are left out. Both schemes' "
                        "runs where the chart shows both. Pareto: no other run is both cheaper and more accurate. "
                        + cheapest_note(frame))]


def cheapest_within(frame, tol: float = 0.01, value: str = "cd", reference: str = "reference"):
    """The row of ``frame`` (``pareto_frame``'s, or the channel's with ``reference="cd_reference"``) with the fewest
    core-seconds among the runs whose ``value`` lies within ``tol`` (relative) of its ``reference`` column, or None
    where no run does: the cost of an answer good to ``tol``."""
    if frame.empty or reference not in frame:
        return None
    close = frame[(frame[value] - frame[reference]).abs() <= tol * frame[reference].abs()]
    return None if close.empty else close.loc[close.core_s.idxmin()]


def cheapest_note(frame, tol: float = 0.01) -> str:
    """The sentence that names the cheapest run within ``tol`` of its reference (``cheapest_within``)."""
    best = cheapest_within(frame, tol)
    within = f"{100 * tol:g} %"
    if best is None:
        return f"No run lies within {within} of its reference."
    levels = f", {int(best.levels)} levels" if best.levels > 1 else ""
    return (f"The cheapest run within {within} of its reference: {best.scheme} ({best.study}, Re {best.re:g}, "
            f"{best.domain} {best.side:g} D, D/dx {best.resolution:g}{levels}), Cd {best.cd:.3f} against "
            f"{best.reference:.3f}, {best.core_s:.0f} core-seconds.")


def stability(ctx: ReportContext) -> list[Path]:
    """The stability study: each configuration's outcome beside the paper's statement about it."""
    ds, df = ctx.study_frame(["stability"])
    return [write_table(stability_frame(ds, df), ctx.out / "stability", f"Stability study ({ctx.fidelity})",
                        _note(ctx, "stability"))]


def boundary(ctx: ReportContext) -> list[Path]:
    """Beyond the paper: the wall-density and outlet-density choices on the base case (studies/boundary.py):
    Cd, its viscous part, the largest density error and the drift of the fluid count."""
    ds, df = ctx.study_frame(["boundary"])
    return [write_table(boundary_frame(ds, df), ctx.out / "boundary", f"Wall and outlet density ({ctx.fidelity})",
                        _note(ctx, "boundary"))]
