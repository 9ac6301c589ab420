"""The ablation artefact: each bundle's pieces switched one at a time on the base case (studies/ablation.py) and on
the channel's 2D-1 (studies/ablation_channel.py): Cd and its error against a reference, the density error, the drift
of the fluid count, the cost, the cheapest run within 1 % of the reference, and the cost against the error."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .analysis import geometry_references, how_it_ended, method_variant, run_series
from .context import ABLATION_CASES as CASES
from .context import ReportContext


def ablation_label(row) -> str:
    """``method_variant`` with the background pressure named where it is the ablation's flipped piece: a paper-scheme
    run without the paper's beta (the paper's own beta study is the paper at every beta, so the label leaves it)."""
    from ..schemes import BUNDLES

    label = method_variant(row)
    beta = row.get("beta")
    if not label.startswith("modern") and isinstance(beta, int | float) and beta != BUNDLES["paper"]["beta"]:
        label = f"{label}, beta={beta:g}"
    return label


def without_shared_options(labels: list[str]) -> list[str]:
    """The labels of one case's runs less the options every one of them carries (the channel's packed start, say),
    which tell the runs of the case no apart; a single run keeps its label."""
    parts = [label.split(", ") for label in labels]
    if len(parts) < 2:
        return list(labels)

    def options(tokens):
        return {t for t in tokens if "=" in t and not t.startswith(("paper", "modern"))}

    shared = set.intersection(*(options(tokens) for tokens in parts))
    kept = [[t for t in tokens if t not in shared] for tokens in parts]
    # method_variant leaves the name 'paper' out where options follow it: put it back before what is left
    return [", ".join(tokens if tokens and tokens[0].startswith(("paper", "modern")) else ["paper", *tokens])
            for tokens in kept]


def ablation_references(df, user=None) -> dict:
    """{run: (reference Cd, source)}: for a channel run at Re 20 the midpoint of the interval of Schaefer & Turek
    (1996) for 2D-1; for a run in the stream its geometry's (``geometry_references``: a ``--reference`` table, or a
    converged ladder among the ablation's own runs); runs with neither are left out."""
    from .channel import benchmark_midpoint, channel_reference

    refs = {}
    channel = (df.get("scene", "stream") == "channel") if len(df) else df
    if len(df):
        bench = channel_reference()
        for _, r in df[channel].iterrows():
            midpoint = benchmark_midpoint(bench, r.re, "cd")
            if math.isfinite(midpoint):
                refs[r.run] = (midpoint, "Schaefer & Turek (1996)")
        stream = df[~channel]
        geometry = geometry_references(stream, user)
        for _, r in stream.iterrows():
            key = (float(r.re), str(r.domain), float(r.side), float(r["shift"]))
            if key in geometry:
                refs[r.run] = geometry[key]
    return refs


def ablation_frame(ds, df, user=None):
    """One row per ablation run: its case (``CASES``, from its study), scheme label, Cd and parts, Cd's error
    against its reference (``ablation_references``) in percent, the largest density error after t* 2, the largest
    change of the fluid count after t* 2, the rest-pressure share of the pressure drag over the last 4 t*, how it
    ended and its cost."""
    import pandas as pd

    refs = ablation_references(df, user)
    rows = []
    for _, r in df.iterrows():
        t, err = run_series(ds, r.run, "max_density_error")
        _, count = run_series(ds, r.run, "n_fluid")
        _, uniform = run_series(ds, r.run, "cd_pressure_uniform")
        after = t > 2.0
        late = t > t[-1] - 4.0
        reference = refs.get(r.run, (math.nan, ""))[0]
        cd_ok = r.cd if r.status == "ok" else math.nan
        rows.append({"case": CASES.get(r.get("study"), str(r.get("study"))), "scheme": ablation_label(r),
                     "resolution": int(r.resolution), "status": r.status, "ended": how_it_ended(r), "cd": r.cd,
                     "cd_pressure": r.cd_pressure, "cd_viscous": r.cd_viscous, "cd_before_fail": r.cd_before_fail,
                     "reference": reference, "cd_error_%": 100.0 * (cd_ok - reference) / reference,
                     "max_density_error_after_t2": float(np.nanmax(err[after])) if after.any() else math.nan,
                     "fluid_count_change_%": 100.0 * (np.nanmax(np.abs(count[after] - count[0])) / count[0])
                     if after.any() else math.nan,
                     "cd_pressure_uniform": float(np.nanmean(uniform[late])) if late.any() else math.nan,
                     "particle_steps": int(r.particle_steps), "core_s": float(r.wall_s) * float(r.threads),
                     "core_us_per_particle_step": 1e6 * float(r.wall_s) * float(r.threads)
                     / max(int(r.particle_steps), 1)})
    if not rows:
        return pd.DataFrame(rows)
    frame = pd.DataFrame(rows)
    for case in frame.case.unique():
        of_case = frame.case == case
        frame.loc[of_case, "scheme"] = without_shared_options(list(frame.scheme[of_case]))
    return frame.sort_values(["case", "resolution", "scheme"]).reset_index(drop=True)


def cheapest_sentences(frame, tol: float = 0.01) -> str:
    """Per case with a reference: the finished run with the fewest core-seconds whose Cd lies within ``tol`` of it
    (``tables.cheapest_within``), or that none does."""
    from .tables import cheapest_within

    within = f"{100 * tol:g} %"
    out = []
    for case, group in frame.groupby("case", sort=False) if len(frame) else []:
        if not np.isfinite(group.reference).any():
            continue
        best = cheapest_within(group[group.status == "ok"], tol)
        if best is None:
            out.append(f"{case}: no run within {within} of its reference.")
        else:
            out.append(f"{case}: the cheapest run within {within} of the reference {best.reference:.3f} is "
                       f"{best.scheme} at D/dx {best.resolution:g}, Cd {best.cd:.3f}, {best.core_s:.0f} "
                       "core-seconds.")
    return " ".join(out)


def ablation_table(ctx: ReportContext, frame) -> list[Path]:
    from .tables import _note, write_table

    note = (_note(ctx, "ablation") + " reference: the benchmark's Cd for 2D-1 (the midpoint of Schaefer & Turek's "
            "interval), a --reference table or a converged ladder for the base case; cd_error_% for finished runs. "
            "fluid_count_change_%: largest |change| after t* 2. " + cheapest_sentences(frame)).strip()
    return [write_table(frame, ctx.out / "ablation", f"The modern scheme piece by piece ({ctx.fidelity})", note)]


def ablation_cost_figure(ctx: ReportContext, frame) -> list[Path]:
    """Core-seconds against |Cd error| for each case with a reference, a label per run, the cheapest run within
    1 % ringed; no figure where no run has a reference."""
    from .figures import _plt, save_figure
    from .tables import cheapest_within

    ok = frame[(frame.status == "ok") & np.isfinite(frame.get("cd_error_%", np.nan))] if len(frame) else frame
    cases = list(dict.fromkeys(ok.case)) if len(ok) else []
    if not cases:
        return []
    plt = _plt()
    fig, axes = plt.subplots(1, len(cases), figsize=(6.5 * len(cases), 4.5), squeeze=False)
    for ax, case in zip(axes[0], cases, strict=True):
        group = ok[ok.case == case]
        error = group["cd_error_%"].abs().clip(lower=1e-3)
        ax.scatter(group.core_s, error, s=22, c=["C1" if s.startswith("modern") else "C0" for s in group.scheme])
        for (_, r), e in zip(group.iterrows(), error, strict=True):
            ax.annotate(r.scheme, (r.core_s, e), textcoords="offset points", xytext=(3, 2), fontsize=6)
        best = cheapest_within(group)
        if best is not None:
            ax.scatter([best.core_s], [max(abs(best["cd_error_%"]), 1e-3)], s=170, facecolors="none",
                       edgecolors="k", lw=1.2)
        ax.axhline(1.0, color="0.6", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("core-seconds")
        ax.set_ylabel("|Cd - reference| / reference, %")
        ax.set_title(f"{case}: cost against error (ringed: the cheapest within 1 %; blue paper-side, orange "
                     "modern-side)", fontsize=8)
    return [save_figure(plt, fig, ctx.out / "ablation_cost.png", dpi=110)]


def ablation(ctx: ReportContext) -> list[Path]:
    """The ablation artefact: Cd(t*) per case, the cost against the error, then the table."""
    from .context import ARTEFACT_STUDIES
    from .figures import cd_history_figure

    ds, df = ctx.study_frame(ARTEFACT_STUDIES["ablation"])
    frame = ablation_frame(ds, df, ctx.reference()) if ds is not None and len(df) else ablation_frame(None, df[:0])
    return cd_history_figure(ctx, "ablation") + ablation_cost_figure(ctx, frame) + ablation_table(ctx, frame)
