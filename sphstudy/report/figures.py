"""Figures: every matplotlib figure of the report (the paper's Figs. 1 and 4-12, the convergence of
Table 1, the speed-accuracy chart and the stability map) and a run's own Cd(t*) plot, as PNG files."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..study import START_UP
from .analysis import (
    COMMON_WINDOW,
    convergence_frame,
    method_variant,
    pareto_frame,
    run_series,
    stability_frame,
    with_window_means,
)
from .context import (
    ABLATION_CASES,
    ARTEFACT_STUDIES,
    FIGURE_STUDY,
    ReportContext,
    apply_overrides,
    case_hash,
    combined_frame,
)
from .paper import VISCOSITIES, reference_table
from .tables import cheapest_within

#: the marker of each failure class on the stability map
FAILURE_MARKERS = {"ok": "o", "nan": "X", "density": "s", "penetration": "^", "clumping": "D", "dt_collapse": "v"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(plt, fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write (creating the folder) and close a figure; returns its path."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def fig1(ctx: ReportContext) -> list[Path]:
    """Paper Fig. 1: the kernels, dW/dq, d2W/dq2 and the 2D Laplacian against q (h = 1)."""
    from ..solver.kernels import evaluate

    plt = _plt()
    q = np.linspace(1e-3, 3.0, 600)
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    for name in ("quadratic", "cubic", "wendland", "quintic"):
        w, d1, d2 = evaluate(name, q, 1.0, 2)
        for ax, y in zip(axes, (w, d1, d2, d2 + d1 / q), strict=True):
            ax.plot(q, y, label=name)
    for ax, title in zip(axes, ("W", "dW/dr", "d2W/dr2", "Laplacian (2D)"), strict=True):
        ax.set_title(title)
        ax.set_xlabel("q = r/h")
        ax.axhline(0, color="k", lw=0.5)
    axes[0].legend()
    return [save_figure(plt, fig, ctx.out / "fig1.png", dpi=110)]


def _label_for(study, r):
    if study.name == "boundary":
        return f"wall {r.body_density}, outlet {r.outflow_density}"
    if study.name == "domain":
        s = f"{r.domain} L={r.side:g}D Re={r.re:g}"
        return s + (f" shift {r['shift']:g}D" if r["shift"] else "")
    if study.name == "resolution":
        return f"D/dx = {int(r.resolution)}"
    if study.name == "ablation":
        return f"{method_variant(r)}, D/dx {int(r.resolution)}"
    return f"{study.parameter} = {r[study.parameter]}"


def cd_history_figure(ctx: ReportContext, name: str) -> list[Path]:
    """Paper Figs. 4-10: Cd against t* for each value of the stage's parameter."""
    from ..steady import running_mean

    plt = _plt()
    study = ctx.studies[FIGURE_STUDY[name]]
    ds, df = ctx.study_frame(ARTEFACT_STUDIES[name])
    groups = [("", df)]
    if study.name == "resolution":
        groups = [(f"Re = {re:g}", g) for re, g in df.groupby("re")]
    if study.name == "ablation":  # a panel per case (the base case, 2D-1) and resolution
        groups = [(f"{ABLATION_CASES.get(name, name)}, D/dx {int(res)}", g)
                  for (name, res), g in df.groupby(["study", "resolution"])] or [("", df)]
    if study.name == "domain":
        groups = [("square, Re 60", df[(df.domain == "square") & (df.re == 60)]),
                  ("shape and shift", df[(df.domain == "rectangle") | (df.re != 60)])]
    fig, axes = plt.subplots(1, len(groups), figsize=(6.5 * len(groups), 4.2), squeeze=False)
    for ax, (title, g) in zip(axes[0], groups, strict=True):
        after_start = []
        for _, r in g.iterrows():
            t, cd = run_series(ds, r.run)
            label = _label_for(study, r)
            if r.status != "ok":
                label += f" (unstable at t* {r.t_fail:.1f})"
            # the raw force is noisy at the particle scale; the running mean over 1 t* shows the trend
            smooth = running_mean(t, cd, 1.0)
            (line,) = ax.plot(t, smooth, lw=1.4, label=label)
            ax.plot(t, cd, lw=0.5, alpha=0.25, color=line.get_color())
            after_start.append(smooth[(t > START_UP) & np.isfinite(smooth)])
        ax.set_xlabel(f"t* = t U / D  (bold: running mean over 1 t*; faint: raw; the start-up before t* {START_UP:g} "
                      "clipped)", fontsize=8)
        ax.set_ylabel("Cd")
        values = np.concatenate(after_start) if after_start else np.array([])
        if values.size:
            lo, hi = np.percentile(values, [1, 99])
            pad = 0.15 * max(hi - lo, 0.05 * abs(hi))
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_title(f"{study.title} {title} ({ctx.fidelity})", fontsize=9)
        ax.legend(fontsize=7)
    return [save_figure(plt, fig, ctx.out / f"{name}.png", dpi=110)]


def fig11(ctx: ReportContext) -> list[Path]:
    """Paper Fig. 11: Cd against Re, at the finest resolution of each ladder, with literature bands."""
    plt = _plt()
    _, df = ctx.study_frame(["reynolds"])
    ref = reference_table("cd_reference")
    paper = reference_table("paper_values")
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.fill_between(ref.re, ref.cd_low, ref.cd_high, color="0.8", label="literature band (cd_reference.csv)")
    ok = df[df.status == "ok"]
    for res, g in ok.groupby("resolution"):
        g = g.sort_values("re")
        ax.errorbar(g.re, g.cd, yerr=g.cd_uncertainty, marker="o", ms=4, lw=1, label=f"sphstudy D/dx = {int(res)}")
    pts = paper[paper.item.isin(["shape", "table2"]) & (paper.side_over_d == 16) & (paper.domain_shape == "square")]
    ax.plot(pts.re, pts.cd_total, "k*", ms=10, label="paper (square 16D)")
    ax.set_xscale("log")
    ax.set_xlabel("Re")
    ax.set_ylabel("Cd")
    ax.legend(fontsize=8)
    ax.set_title(f"Cd against Re ({ctx.fidelity})")
    return [save_figure(plt, fig, ctx.out / "fig11.png", dpi=110)]


def _cell_mean(x, y, value, extent, cell: float = 0.04):
    """The mean of a particle field over square cells of ``cell`` D in ``extent`` (NaN where no particle): an
    image that a PNG compresses, where a scatter of every particle does not."""
    bins = (int(round((extent[1] - extent[0]) / cell)), int(round((extent[3] - extent[2]) / cell)))
    limits = ((extent[0], extent[1]), (extent[2], extent[3]))
    total, _, _ = np.histogram2d(x, y, bins=bins, range=limits, weights=value)
    count, _, _ = np.histogram2d(x, y, bins=bins, range=limits)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (total / count).T


def fig12(ctx: ReportContext) -> list[Path]:
    """Paper Fig. 12: velocity magnitude and vectors around the cylinder at several Re, beside the vorticity
    (sphstudy.export.snapshot_fields, the SPH velocity gradient), all from each run's last snapshot."""
    from ..export import snapshot_fields

    plt = _plt()
    _, df = ctx.study_frame(["reynolds"])
    ok = df[df.status == "ok"].sort_values("resolution").groupby("re").tail(1).sort_values("re")
    panels = [r for _, r in ok.iterrows() if (ctx.root / "runs" / r.run / "snapshots.nc").exists()]
    if not panels:
        raise RuntimeError("fig12: no field snapshots found (runs write snapshots.nc at their end)")
    fig, axes = plt.subplots(len(panels), 3, figsize=(13, 2.4 * len(panels)), squeeze=False)
    for r, row in zip(panels, axes, strict=True):
        snaps, case = snapshot_fields(ctx.root / "runs" / r.run)
        s = snaps[-1]
        fluid = s["kind"] == 0
        x = s["points"][fluid, 0] / case.diameter - case.center[0] / case.diameter
        y = s["points"][fluid, 1] / case.diameter - case.center[1] / case.diameter
        u, v = (s["velocity"][fluid] / case.velocity).T
        extent, cell = (-2, 4, -2, 2), 1.5 / float(r.resolution)
        im = row[0].imshow(_cell_mean(x, y, np.hypot(u, v), extent, cell), origin="lower", extent=extent,
                           cmap="viridis", vmin=0, vmax=1.5)
        fig.colorbar(im, ax=row[0], label="|v| / U")
        coarse = 0.2
        gx, gy = np.meshgrid(np.arange(extent[0], extent[1], coarse) + coarse / 2,
                             np.arange(extent[2], extent[3], coarse) + coarse / 2)
        row[1].quiver(gx, gy, _cell_mean(x, y, u, extent, coarse), _cell_mean(x, y, v, extent, coarse), scale=30,
                      width=0.003)
        im = row[2].imshow(_cell_mean(x, y, s["vorticity"][fluid], extent, cell), origin="lower", extent=extent,
                           cmap="RdBu_r", vmin=-5, vmax=5)
        fig.colorbar(im, ax=row[2], label="vorticity [U / D]")
        for ax, what in zip(row, ("speed", "velocity", "vorticity"), strict=True):
            ax.add_patch(plt.Circle((0, 0), 0.5, color="k"))
            ax.set_aspect("equal")
            ax.set_xlim(-2, 4)
            ax.set_ylim(-2, 2)
            ax.set_title(f"{what}: Re {r.re:g}, D/dx {int(r.resolution)}, t* {s['t']:.1f}", fontsize=9)
    return [save_figure(plt, fig, ctx.out / "fig12.png", dpi=80)]


def convergence_figure(ctx: ReportContext, window=COMMON_WINDOW) -> list[Path]:
    """Beyond Table 1: each viscosity formula's total and viscous window Cd against D/dx, filled where the
    run was steady, open where it failed later, beside the paper's D/dx 30 values."""
    ds, df = ctx.study_frame(["viscosity_resolution"])
    rows, _ = convergence_frame(with_window_means(ds, df, window))
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, visc in enumerate(VISCOSITIES):
        color = f"C{i}"
        of_formula = rows[rows.viscosity == visc]
        for k, (variant, g) in enumerate(of_formula.groupby("variant", sort=False)):
            label = visc + ("" if variant == "paper" else f", {variant}")
            style = ("-", ":", "--", "-.")[k % 4]
            for ax, key in ((axes[0], "cd_window"), (axes[1], "cd_viscous_window")):
                ax.plot(g.resolution, g[key], style, color=color, lw=1)
                ok = (g.status == "ok").to_numpy()
                ax.plot(g.resolution[ok], g[key][ok], "o", color=color, label=label)
                ax.plot(g.resolution[~ok], g[key][~ok], "o", mfc="none", color=color,
                        label=None if ok.any() else label)
        if len(of_formula):
            axes[0].axhline(float(of_formula.cd_paper.iloc[0]), color=color, ls="--", lw=0.8)
            axes[1].axhline(float(of_formula.cd_viscous_paper.iloc[0]), color=color, ls="--", lw=0.8)
    for ax, title in zip(axes, ("total Cd", "viscous Cd"), strict=True):
        ax.set_xlabel("D/dx")
        ax.set_ylabel(f"{title}, mean over t* {window[0]:g}-{window[1]:g}")
        ax.set_title(f"{title} against resolution ({ctx.fidelity}); dashed: paper (D/dx 30)")
    axes[0].legend(fontsize=8, title="filled: steady; open: failed later")
    return [save_figure(plt, fig, ctx.out / "table1_convergence.png")]


def pareto_chart(ctx: ReportContext, studies=None, also=()) -> list[Path]:
    """Beyond the paper: cost against |Cd - reference| of every finished run with a reference, and the
    Pareto front numbered as in pareto.md; the runs of the contexts in ``also`` (the other scheme) join
    ``ctx``'s, against the same references.  Colour: the study; marker: the scheme (and its variants), a
    triangle for a refined run of either.  No figure when no run has a reference."""
    df = combined_frame((ctx, *also), studies or ARTEFACT_STUDIES["pareto"])
    frame = pareto_frame(df, ctx.reference())
    if frame.empty:
        return []
    from matplotlib.lines import Line2D

    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.5, 5))
    study_names = list(dict.fromkeys(frame.study))
    colour = {name: f"C{k % 10}" for k, name in enumerate(study_names)}
    base = ["refined" if lev > 1 else "modern" if str(v).startswith("modern") else "paper"
            for v, lev in zip(frame.scheme, frame.levels, strict=True)]
    marker = {"paper": "o", "modern": "s", "refined": "^"}
    for (name, scheme), g in frame.assign(base=base).groupby(["study", "base"]):
        ax.scatter(g.core_s, g.error, s=20, c=colour[name], marker=marker[scheme], alpha=0.85)
    f = frame[frame.pareto].reset_index(drop=True)
    ax.plot(f.core_s, f.error, "k-", lw=1)
    # numbers, not the method text, at the points: the front's methods are listed in pareto.md
    for k, r in f.iterrows():
        ax.annotate(str(k + 1), (r.core_s, r.error), textcoords="offset points", xytext=(3, 3), fontsize=7)
    best = cheapest_within(frame)
    if best is not None:
        ax.scatter([best.core_s], [best.error], s=160, facecolors="none", edgecolors="k", lw=1.2)
    handles = [Line2D([], [], ls="", marker="o", color=colour[name], label=name) for name in study_names]
    handles += [Line2D([], [], ls="", marker=marker[s], color="0.35", label=f"{s} scheme and variants")
                for s in ("paper", "modern") if s in base]
    if "refined" in base:
        handles.append(Line2D([], [], ls="", marker="^", color="0.35", label="refined (refinement.levels > 1)"))
    handles.append(Line2D([], [], color="k", lw=1, label="Pareto front (numbered as in pareto.md)"))
    if best is not None:
        handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec="k", ms=10,
                              label=f"cheapest within 1 %: {best.core_s:.0f} core-s"))
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_xscale("log")
    # errors span three decades (the quadratic kernel's 2 beside converged runs' 0.001); the reference rung
    # itself sits at 0, on the linear part below 1e-3
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_ylim(0.0, 2.0 * float(frame.error.max()))
    ax.set_xlabel("cost (core-seconds)")
    ax.set_ylabel("|Cd - reference of the same geometry| (linear below 0.001)")
    ax.set_title(f"Speed against accuracy ({ctx.fidelity})")
    return [save_figure(plt, fig, ctx.out / "pareto.png", dpi=110)]


def panel_sweeps(study, fidelity: str) -> tuple:
    """The sweeps a study runs at a fidelity (its quick or ci replacements where it has them), one map panel
    each."""
    if fidelity == "ci":
        if study.ci_sweeps is not None:
            return study.ci_sweeps
        first = (study.quick_sweeps or study.sweeps)[0]
        key = next(iter(first))
        return ({key: list(first[key])[:2]},)
    if fidelity == "quick" and study.quick_sweeps:
        return study.quick_sweeps
    return study.sweeps


def stability_map(ctx: ReportContext) -> list[Path]:
    """A map per panel of the stability study: outcome colour, failure-class marker."""
    plt = _plt()
    study = ctx.studies["stability"]
    fidelity = ctx.fidelity
    ds, df = ctx.study_frame(["stability"])
    frame = stability_frame(ds, df)
    sweeps = panel_sweeps(study, fidelity)
    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.3 * len(sweeps), 4), squeeze=False)
    for ax, sweep in zip(axes[0], sweeps, strict=True):
        keys = list(sweep)
        xk, yk = keys[0], keys[1] if len(keys) > 1 else keys[0]
        # the panel's runs: the cases this sweep makes at this fidelity, by their hash
        panel = dataclasses.replace(study, sweeps=(sweep,), quick_sweeps=None, ci_sweeps=(sweep,))
        hashes = {case_hash(apply_overrides(c, ctx.overrides, swept)) for c, swept in panel.swept_cases(fidelity)}
        sub = frame[frame.run.isin(hashes)] if len(frame) else frame
        xs = {str(v): i for i, v in enumerate(sweep[xk])}
        ys = {str(v): i for i, v in enumerate(sweep[yk])}
        for _, r in sub.iterrows():
            xi, yi = xs.get(str(r[xk])), ys.get(str(r[yk]))
            if xi is None or yi is None:
                continue
            ax.scatter(xi, yi, s=160, c="tab:green" if r.status == "ok" else "tab:red",
                       marker=FAILURE_MARKERS.get(r.failure, "P"), edgecolors="k")
            txt = f"Cd {r.cd:.2f}" if r.status == "ok" else f"{r.failure}\nt*={r.t_fail:.1f}"
            ax.annotate(txt, (xi, yi), textcoords="offset points", xytext=(0, 12), ha="center", fontsize=7)
        ax.set_xticks(range(len(xs)), list(xs))
        ax.set_yticks(range(len(ys)), list(ys))
        ax.set_xlabel(xk)
        ax.set_ylabel(yk)
        ax.set_xlim(-0.6, len(xs) - 0.4)
        ax.set_ylim(-0.6, len(ys) - 0.4)
    handles = [plt.Line2D([], [], marker=m, ls="", color="k", label=k) for k, m in FAILURE_MARKERS.items()]
    axes[0][-1].legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle(f"Stability map ({fidelity})\ngreen: stable, red: unstable; marker: failure class", fontsize=9)
    return [save_figure(plt, fig, ctx.out / "stability.png", dpi=110)]
