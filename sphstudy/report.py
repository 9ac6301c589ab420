"""Artefacts: the paper's tables and figures, the speed-accuracy chart and the stability map.

    python -m sphstudy.report table1 --fidelity quick
    python -m sphstudy.report all --fidelity quick

Each artefact runs what is missing of its studies through the same run-or-skip task as the
sweeps (finished runs are reused through their hash), collects the study's runs into one dataset,
and writes Markdown + CSV tables (with the paper's value and the relative difference beside ours)
or PNG figures under ``results/report/<fidelity>/``.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np

from .run import running_mean
from .studies import FIDELITIES, load_studies

ARTEFACTS = ("table1", "table2", "table3", "fig1", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10",
             "fig11", "fig12", "pareto", "stability", "boundary", "table1_convergence", "ablation")
FIGURE_STUDY = {"fig4": "kernel", "fig5": "alpha", "fig6": "viscosity", "fig7": "beta", "fig8": "lam",
                "fig9": "domain", "fig10": "resolution", "boundary": "boundary", "ablation": "ablation"}
ARTEFACT_STUDIES = {"table1": ["viscosity"], "table1_convergence": ["viscosity_resolution"], "table2": ["domain"],
                    "table3": ["reynolds"], "fig1": [],
                    "fig11": ["reynolds"], "fig12": ["reynolds"], "stability": ["stability"],
                    "pareto": ["kernel", "alpha", "viscosity", "beta", "lam", "domain", "resolution", "reynolds",
                               "boundary", "ablation"],
                    "ablation": ["ablation"],
                    **{k: [v] for k, v in FIGURE_STUDY.items()}}


def reference_table(name: str):
    """The packaged reference CSV (``paper_values`` or ``cd_reference``) as a DataFrame."""
    import pandas as pd

    with resources.files("sphstudy.data").joinpath(f"{name}.csv").open() as fh:
        return pd.read_csv(fh)


# -- running and collecting ----------------------------------------------------------------------------
def ensure_runs(cases: list[dict], root: Path, progress: bool = True) -> list[str]:
    """Run (or skip, when complete) every case; return their run hashes in order."""
    from . import io
    from .cli import execute
    from .config import derive

    hashes = []
    for i, cfg in enumerate(cases):
        digest = io.config_hash(derive(cfg).config)
        hashes.append(digest)
        if io.is_current(io.run_dir(root, digest) / io.RUN_FILE):
            continue
        execute(dict(cfg, output=str(root), progress=progress), label=f"{i + 1}/{len(cases)}")
    return hashes


#: False (``--no-run``): build artefacts from the finished runs only, and say which are missing
RUN_MISSING = True

#: ``--set KEY=VALUE`` overrides applied to every case of every study (dotted keys reach nested
#: groups, e.g. {"numerics": {"force_sampling": "instant"}}), so a study can be built under a variant
OVERRIDES: dict = {}


def parse_override(text: str) -> dict:
    """'numerics.force_sampling=instant' -> {'numerics': {'force_sampling': 'instant'}} (the value read
    as YAML, so numbers and booleans keep their type); 'scheme=modern' -> the bundle's slot values and
    settings (sphstudy.schemes.BUNDLES), which a later --set can override piece by piece."""
    import yaml

    from .schemes import BUNDLES

    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"--set {text!r} is not KEY=VALUE")
    if key.strip() == "scheme":
        if value.strip() not in BUNDLES:
            raise ValueError(f"--set scheme={value.strip()!r} is not known; allowed: {', '.join(BUNDLES)}")
        bundle = BUNDLES[value.strip()]
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in bundle.items() if v != {}}
    out = parsed = {}
    *parents, leaf = key.strip().split(".")
    for name in parents:
        out[name] = {}
        out = out[name]
    out[leaf] = yaml.safe_load(value)
    return parsed


def with_overrides(cfg: dict, overrides: dict) -> dict:
    """``cfg`` with ``overrides`` merged in, nested groups merged key by key."""
    merged = dict(cfg)
    for key, value in overrides.items():
        if isinstance(value, dict):
            merged[key] = with_overrides(dict(merged.get(key) or {}), value)
        else:
            merged[key] = value
    return merged


def study_frame(study_names: list[str], fidelity: str, root: Path, run: bool | None = None):
    """(dataset, summary DataFrame) of the runs of the named studies, each row tagged with its study."""
    import pandas as pd

    from . import io
    from .config import derive

    run = RUN_MISSING if run is None else run
    studies = load_studies()
    wanted = {}
    for name in study_names:
        cases = [with_overrides(c, OVERRIDES) for c in studies[name].cases(fidelity)]
        hashes = ensure_runs(cases, root) if run else [io.config_hash(derive(c).config) for c in cases]
        missing = [h for h in hashes if not io.is_current(io.run_dir(root, h) / io.RUN_FILE)]
        if missing:
            print(f"sphstudy.report: study {name} ({fidelity}): {len(missing)} of {len(hashes)} runs not finished "
                  f"or stale (left out): {' '.join(missing)}", flush=True)
        for h in hashes:
            wanted.setdefault(h, name)
    ds, _ = io.collect(root)
    if ds is None:
        from .config import SWEPT

        return None, pd.DataFrame(columns=[*SWEPT, "run", "study", "cd", "cd_viscous", "cd_pressure", "status"])
    stale = set(ds["run"].values[ds["stale"].values == 1].tolist()) if "stale" in ds else set()
    keep = [r for r in ds["run"].values if str(r) in wanted and str(r) not in stale]
    ds = ds.sel(run=keep)
    df = io.summary(ds)
    df["study"] = [wanted[r] for r in df["run"]]
    df["threads"] = ds["threads"].values if "threads" in ds else 1
    return ds, df


def _series(ds, run_id, key="cd"):
    r = ds.sel(run=run_id)
    n = int(r["n_samples"].values)
    return r["t"].values[:n], r[key].values[:n]


def _write_table(df, out: Path, title: str, note: str = "") -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out.with_suffix(".csv"), index=False)
    lines = [f"# {title}", ""]
    if note:
        lines += [note, ""]
    cols = list(df.columns)
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            cells.append(f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else ("" if v is None else str(v)))
        lines.append("| " + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    return out.with_suffix(".md")


def _rel(ours, theirs):
    return 100.0 * (ours - theirs) / theirs if theirs and math.isfinite(theirs) else math.nan


# -- tables --------------------------------------------------------------------------------------------
def table1(fidelity, root, out):
    """Paper Table 1: total and viscous Cd for each viscosity formula (Section 4.2.3)."""
    import pandas as pd

    _, df = study_frame(["viscosity"], fidelity, root)
    paper = reference_table("paper_values").query("item == 'table1'").set_index("viscosity")
    rows = []
    for visc in ("morris", "shao_lo", "takeda", "incompressible"):
        r = df[df.viscosity == visc]
        cd = float(r.cd.iloc[0]) if len(r) else math.nan
        cdv = float(r.cd_viscous.iloc[0]) if len(r) else math.nan
        p_cd, p_cdv = float(paper.loc[visc, "cd_total"]), float(paper.loc[visc, "cd_viscous"])
        rows.append({"viscosity": visc, "cd": cd, "cd_paper": p_cd, "cd_diff_%": _rel(cd, p_cd),
                     "cd_viscous": cdv, "cd_viscous_paper": p_cdv, "cd_viscous_diff_%": _rel(cdv, p_cdv),
                     "cd_pressure": float(r.cd_pressure.iloc[0]) if len(r) else math.nan,
                     "cd_before_fail": float(r.cd_before_fail.iloc[0]) if len(r) else math.nan,
                     "cd_viscous_before_fail": float(r.cd_viscous_before_fail.iloc[0]) if len(r) else math.nan,
                     "status": r.status.iloc[0] if len(r) else "missing",
                     "t_stop": float(r.t_stop.iloc[0]) if len(r) else math.nan,
                     "wall_s": float(r.wall_s.iloc[0]) if len(r) else math.nan})
    return [_write_table(pd.DataFrame(rows), out / "table1", f"Table 1 ({fidelity} fidelity)",
                         _fidelity_note("viscosity", fidelity))]


def table2(fidelity, root, out):
    """Paper Table 2: Cd against the side of the square domain (Section 4.2.6), plus shape and shift."""
    import pandas as pd

    _, df = study_frame(["domain"], fidelity, root)
    paper = reference_table("paper_values")
    target = 1.41
    rows = []
    for _, r in df.sort_values(["re", "domain", "shift", "side"]).iterrows():
        match = paper[(paper.item.isin(["table2", "shape", "shift"])) & (paper.re == r.re)
                      & (paper.domain_shape == r.domain) & (paper.side_over_d == r.side)]
        if r["shift"] != 0:
            match = match[match.item == "shift"]
        else:
            match = match[match.item != "shift"]
        p_cd = float(match.cd_total.iloc[0]) if len(match) else math.nan
        rows.append({"re": r.re, "domain": r.domain, "side": r.side, "shift": r["shift"], "resolution": r.resolution,
                     "cd": r.cd, "cd_uncertainty": r.cd_uncertainty, "cd_paper": p_cd,
                     "diff_vs_paper_%": _rel(r.cd, p_cd),
                     "diff_vs_1.41_%": _rel(r.cd, target) if r.re == 60 else math.nan,
                     "cd_before_fail": r.cd_before_fail, "status": r.status, "t_stop": r.t_stop,
                     "wall_s": r.wall_s})
    return [_write_table(pd.DataFrame(rows), out / "table2", f"Table 2 ({fidelity} fidelity)",
                         _fidelity_note("domain", fidelity)
                         + " 'diff_vs_1.41' is against the paper's target (Anderson 2007).")]


def table3_frame(df, tol=0.02):
    """Paper Table 3, computed: for each Re the smallest D/dx on the ladder whose steady Cd differs
    from the next finer one by less than ``tol`` (relative)."""
    import pandas as pd

    paper = reference_table("paper_values").query("item == 'table3'").set_index("re")
    rows = []
    for re, every in df.groupby("re"):
        failed = every[every.status != "ok"].sort_values("resolution")
        group = every[every.status == "ok"]
        g = group.sort_values("resolution")
        res, cds = g.resolution.to_numpy(), g.cd.to_numpy()
        chosen = math.nan
        for k in range(len(res) - 1):
            if abs(cds[k] - cds[k + 1]) < tol * abs(cds[k + 1]):
                chosen = res[k]
                break
        rows.append({"re": re, "ladder": " ".join(str(int(v)) for v in res),
                     "cd_ladder": " ".join(f"{v:.3f}" for v in cds),
                     "resolution": chosen, "resolution_paper": float(paper.resolution.get(re, math.nan)),
                     "cd_at_resolution": float(cds[list(res).index(chosen)]) if math.isfinite(chosen) else math.nan,
                     # a rung that failed breaks the ladder: say which, how and when
                     "failed": "; ".join(f"{int(f.resolution)}: {failure_class(f.status, f.reason)} at "
                                         f"t* {f.t_fail:.1f}" for _, f in failed.iterrows())})
    return pd.DataFrame(rows)


def table3(fidelity, root, out, tol=0.02):
    _, df = study_frame(["reynolds"], fidelity, root)
    frame = table3_frame(df, tol)
    return [_write_table(frame, out / "table3", f"Table 3 ({fidelity} fidelity)",
                         _fidelity_note("reynolds", fidelity)
                         + f" Smallest D/dx whose Cd is within {100 * tol:g}% of the next finer one;"
                         " NaN: not converged on this ladder.")]


def _fidelity_note(study_name, fidelity):
    study = load_studies()[study_name]
    doc = f"Study `{study.name}` (paper Section {study.section}) at `{fidelity}` fidelity."
    if fidelity != "paper":
        doc += f" Changes from the paper's setup: {study.quick}."
    return doc


# -- figures -------------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save_figure(plt, fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write (creating the folder) and close a figure; returns its path."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def fig1(fidelity, root, out):
    """Paper Fig. 1: the kernels, dW/dq, d2W/dq2 and the 2D Laplacian against q (h = 1)."""
    from .solver.kernels import evaluate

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
    path = _save_figure(plt, fig, out / "fig1.png", dpi=110)
    return [path]


def cd_history_figure(name, fidelity, root, out):
    """Paper Figs. 4-10: Cd against t* for each value of the stage's parameter."""
    plt = _plt()
    study = load_studies()[FIGURE_STUDY[name]]
    ds, df = study_frame([study.name], fidelity, root)
    groups = [("", df)]
    if study.name == "resolution":
        groups = [(f"Re = {re:g}", g) for re, g in df.groupby("re")]
    if study.name == "ablation":
        groups = [(f"D/dx {int(res)}", g) for res, g in df.groupby("resolution")] or [("", df)]
    if study.name == "domain":
        groups = [("square, Re 60", df[(df.domain == "square") & (df.re == 60)]),
                  ("shape and shift", df[(df.domain == "rectangle") | (df.re != 60)])]
    fig, axes = plt.subplots(1, len(groups), figsize=(6.5 * len(groups), 4.2), squeeze=False)
    for ax, (title, g) in zip(axes[0], groups, strict=True):
        for _, r in g.iterrows():
            t, cd = _series(ds, r.run)
            label = _label_for(study, r)
            if r.status != "ok":
                label += f" (unstable at t* {r.t_fail:.1f})"
            # the raw force is noisy at the particle scale; the running mean over 1 t* shows the trend
            (line,) = ax.plot(t, running_mean(t, cd, 1.0), lw=1.4, label=label)
            ax.plot(t, cd, lw=0.5, alpha=0.25, color=line.get_color())
        ax.set_xlabel("t* = t U / D  (bold: running mean over 1 t*; faint: raw)")
        ax.set_ylabel("Cd")
        ax.set_ylim(0, 4)
        ax.set_title(f"{study.title} {title} ({fidelity})")
        ax.legend(fontsize=8)
    path = _save_figure(plt, fig, out / f"{name}.png", dpi=110)
    return [path]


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


def fig11(fidelity, root, out):
    """Paper Fig. 11: Cd against Re, at the finest resolution of each ladder, with literature bands."""
    plt = _plt()
    _, df = study_frame(["reynolds"], fidelity, root)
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
    ax.set_title(f"Cd against Re ({fidelity})")
    path = _save_figure(plt, fig, out / "fig11.png", dpi=110)
    return [path]


def fig12(fidelity, root, out):
    """Paper Fig. 12: velocity magnitude and vectors around the cylinder at several Re (final snapshots)."""
    import xarray as xr

    plt = _plt()
    _, df = study_frame(["reynolds"], fidelity, root)
    ok = df[df.status == "ok"].sort_values("resolution").groupby("re").tail(1).sort_values("re")
    panels = []
    for _, r in ok.iterrows():
        path = Path(root) / "runs" / r.run / "snapshots.nc"
        if path.exists():
            panels.append((r, path))
    if not panels:
        raise RuntimeError("fig12: no field snapshots found (runs write snapshots.nc at their end)")
    fig, axes = plt.subplots(len(panels), 2, figsize=(10, 2.6 * len(panels)), squeeze=False)
    for (r, path), row in zip(panels, axes, strict=True):
        with xr.open_dataset(path) as snap:
            k = snap.sizes.get("snapshot", 1) - 1
            s = snap.isel(snapshot=k) if "snapshot" in snap.dims else snap
            x, y = s["x"].values, s["y"].values
            u, v = s["u"].values, s["v"].values
        good = np.isfinite(x)
        x, y, u, v = x[good], y[good], u[good], v[good]
        cx, cy = np.nanmedian(x), np.nanmedian(y)
        near = (np.abs(x - cx) < 4) & (np.abs(y - cy) < 2)
        sc = row[0].scatter(x[near] - cx, y[near] - cy, c=np.hypot(u[near], v[near]), s=2, cmap="viridis",
                            vmin=0, vmax=1.5)
        fig.colorbar(sc, ax=row[0], label="|v| / U")
        step = max(int(near.sum() / 1500), 1)
        idx = np.nonzero(near)[0][::step]
        row[1].quiver(x[idx] - cx, y[idx] - cy, u[idx], v[idx], scale=30, width=0.002)
        for ax in row:
            ax.add_patch(plt.Circle((0, 0), 0.5, color="k"))
            ax.set_aspect("equal")
            ax.set_xlim(-2, 4)
            ax.set_ylim(-2, 2)
            ax.set_title(f"Re = {r.re:g}, D/dx = {int(r.resolution)}, t* = {r.t_stop:.1f}")
    path = _save_figure(plt, fig, out / "fig12.png", dpi=100)
    return [path]


# -- beyond the paper: speed against accuracy, stability map -----------------------------------------------
#: the columns that make two runs the same geometry and flow (their converged Cd is the same number)
GEOMETRY = ("re", "domain", "side", "shift")
#: the columns that make two runs of one geometry the same method (a resolution ladder)
METHOD = ("kernel", "viscosity", "eos", "alpha", "beta", "lam", "wall", "open_boundary", "density", "integrator",
          "start")

#: a user's reference table for the Pareto chart (``--reference FILE``: CSV with columns re, domain, side,
#: shift, cd and optionally source); None: the Richardson limit of the finest ladder of each geometry
REFERENCE_FILE: str | None = None


def geometry_references(df, user=None) -> dict:
    """{(re, domain, side, shift): (reference Cd, source)}: the user's table where it has the geometry, else
    the observed-order Richardson limit (``richardson``) of that geometry's ladder (one method, three or
    more resolutions of finished runs) that reaches the finest resolution.  A geometry with neither has no
    reference: a periodic 8D box's converged Cd differs from the unbounded flow's by more than the errors
    being ranked, so literature values of the unbounded flow are no reference for it."""
    refs = {}
    if user is not None:
        for _, u in user.iterrows():
            key = (float(u.re), str(u.domain), float(u.side), float(u["shift"]))
            refs[key] = (float(u.cd), str(u.get("source", "reference table")))
    ok = df[(df.status == "ok") & df.cd.notna()] if len(df) else df
    for key, geometry in ok.groupby(list(GEOMETRY)) if len(ok) else []:
        key = (float(key[0]), str(key[1]), float(key[2]), float(key[3]))
        if key in refs:
            continue
        best = None
        method_cols = [c for c in METHOD if c in geometry]
        for method, ladder in geometry.groupby(method_cols, dropna=False):
            ladder = ladder.groupby("resolution").cd.mean()
            if len(ladder) < 3:
                continue
            _, limit = richardson(list(ladder.index), list(ladder.values))
            if math.isfinite(limit) and (best is None or ladder.index.max() > best[0]):
                labels = dict(zip(method_cols, method if isinstance(method, tuple) else (method,), strict=True))
                name = f"{labels.get('kernel')}/{labels.get('viscosity')}/{scheme_label_of(labels)}"
                rungs = ",".join(str(int(r)) for r in ladder.index)
                best = (ladder.index.max(), limit, f"Richardson limit of {name} at D/dx {rungs}")
        if best is not None:
            refs[key] = (best[1], best[2])
    return refs


def scheme_label_of(row) -> str:
    from .schemes import scheme_label

    return scheme_label(row)


def pareto_frame(df, user=None):
    """Cost (core-seconds, particle-steps) against |Cd - reference| and the Pareto front; the reference
    of a run is that of its geometry (``geometry_references``)."""
    refs = geometry_references(df, user)
    rows = []
    for _, r in df[df.status == "ok"].iterrows():
        key = (float(r.re), str(r.domain), float(r.side), float(r["shift"]))
        if key not in refs or not math.isfinite(r.cd):
            continue
        ref, source = refs[key]
        rows.append({"study": r.study, "kernel": r.kernel, "viscosity": r.viscosity, "alpha": r.alpha, "beta": r.beta,
                     "lam": r.lam, "domain": r.domain, "side": r.side, "resolution": r.resolution, "re": r.re,
                     "scheme": method_variant(r),
                     "cd": r.cd, "reference": ref, "source": source, "error": abs(r.cd - ref),
                     "core_s": r.wall_s * float(r.threads), "particle_steps": r.particle_steps})
    import pandas as pd

    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    frame = frame.sort_values(["core_s", "error"]).reset_index(drop=True)
    best = math.inf
    front = []
    for err in frame.error:
        front.append(err < best)
        best = min(best, err)
    frame["pareto"] = front
    return frame


def pareto(fidelity, root, out, studies=None):
    import pandas as pd

    plt = _plt()
    _, df = study_frame(studies or ARTEFACT_STUDIES["pareto"], fidelity, root)
    frame = pareto_frame(df, pd.read_csv(REFERENCE_FILE) if REFERENCE_FILE else None)
    if frame.empty:
        md = _write_table(frame, out / "pareto", f"Speed against accuracy ({fidelity})",
                          "No run has a reference of its geometry (a --reference table, or a ladder of three or "
                          "more resolutions of one method).")
        return [md]
    fig, ax = plt.subplots(figsize=(7, 5))
    for study, g in frame.groupby("study"):
        ax.scatter(g.core_s, g.error, s=18, label=study)
    f = frame[frame.pareto]
    ax.plot(f.core_s, f.error, "k-", lw=1, label="Pareto front")
    for _, r in f.iterrows():
        ax.annotate(f"{r.kernel},{r.viscosity},a={r.alpha:g},{r.domain[0]}{r.side:g},D/dx={int(r.resolution)},"
                    f"Re={r.re:g},{r.scheme}", (r.core_s, r.error), fontsize=6)
    ax.set_xscale("log")
    ax.set_xlabel("cost (core-seconds)")
    ax.set_ylabel("|Cd - reference|")
    ax.legend(fontsize=7)
    ax.set_title(f"Speed against accuracy ({fidelity})")
    path = _save_figure(plt, fig, out / "pareto.png", dpi=110)
    md = _write_table(frame, out / "pareto", f"Speed against accuracy ({fidelity})",
                      "Reference: the Cd of the run's own geometry (Re, domain, side, shift): a --reference table, "
                      "else the Richardson limit of that geometry's finest ladder of three or more resolutions; runs "
                      "of a geometry with neither are left out. Pareto: no other run is both cheaper and more "
                      "accurate.")
    return [path, md]


FAILURE_MARKERS = {"ok": "o", "nan": "X", "density": "s", "penetration": "^", "clumping": "D", "dt_collapse": "v"}


def failure_class(status, reason):
    if status == "ok":
        return "ok"
    return str(reason).split(":")[0]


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


def stability(fidelity, root, out):
    """A map per panel of the stability study: outcome colour, failure-class marker; and a table."""
    import pandas as pd

    plt = _plt()
    study = load_studies()["stability"]
    ds, df = study_frame(["stability"], fidelity, root)
    sweeps = study.quick_sweeps if fidelity != "paper" and study.quick_sweeps else study.sweeps
    rows = []
    for _, r in df.iterrows():
        t, cd = _series(ds, r.run)
        end = t[-1]
        before = cd[t > end - 2.0]
        rows.append({"kernel": r.kernel, "viscosity": r.viscosity, "eos": r.eos, "alpha": r.alpha, "beta": r.beta,
                     "lam": r.lam, "resolution": r.resolution, "re": r.re, "status": r.status,
                     "failure": failure_class(r.status, r.reason), "t_fail": r.t_fail, "t_stop": r.t_stop,
                     "cd": r.cd, "cd_before_end": float(np.nanmean(before)) if len(before) else math.nan,
                     "paper": paper_expectation(r), "reason": r.reason})
    frame = pd.DataFrame(rows)
    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.3 * len(sweeps), 4), squeeze=False)
    for ax, sweep in zip(axes[0], sweeps, strict=True):
        keys = list(sweep)
        xk, yk = keys[0], keys[1] if len(keys) > 1 else keys[0]
        sel = np.ones(len(frame), dtype=bool)
        for k in frame.columns:
            if k in sweep or k not in study.base:
                continue
            base_v = dict(study.base, **(study.quick if fidelity != "paper" else {}))[k]
            sel &= frame[k].astype(str).to_numpy() == str(base_v)
        sub = frame[sel & frame[xk].astype(str).isin([str(v) for v in sweep[xk]])]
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
    axes[0][-1].legend(handles=handles, fontsize=7, loc="upper right")
    fig.suptitle(f"Stability map ({fidelity}): green stable, red unstable; marker = failure class")
    path = _save_figure(plt, fig, out / "stability.png", dpi=110)
    md = _write_table(frame, out / "stability", f"Stability study ({fidelity})", _fidelity_note("stability", fidelity))
    return [path, md]


def boundary(fidelity, root, out):
    """Beyond the paper: the wall-density and outlet-density choices on the base case (studies/boundary.py):
    Cd, its viscous part, the largest density error and the drift of the fluid count, beside Cd(t)."""
    import pandas as pd

    figure = cd_history_figure("boundary", fidelity, root, out)
    ds, df = study_frame(["boundary"], fidelity, root, run=False)  # cd_history_figure above ran them
    paper = reference_table("paper_values").query("item == 'table1' and viscosity == 'morris'")
    rows = []
    for _, r in df.iterrows():
        t, err = _series(ds, r.run, "max_density_error")
        _, count = _series(ds, r.run, "n_fluid")
        after_start = t > 2.0  # the impulsive start puts ~0.1 on every run in the first t*
        err_after = float(np.nanmax(err[after_start])) if after_start.any() else math.nan
        rows.append({"body_density": r.body_density, "outflow_density": r.outflow_density, "resolution": r.resolution,
                     "cd": r.cd, "cd_viscous": r.cd_viscous, "cd_before_fail": r.cd_before_fail,
                     "cd_paper": float(paper.cd_total.iloc[0]),
                     "max_density_error_after_t2": err_after,
                     "fluid_count_change_%": 100.0 * (count[-1] - count[0]) / count[0],
                     "status": r.status, "t_stop": r.t_stop, "wall_s": r.wall_s})
    table = _write_table(pd.DataFrame(rows), out / "boundary", f"Wall and outlet density ({fidelity})",
                         _fidelity_note("boundary", fidelity))
    return figure + [table]


# -- Table 1 against resolution --------------------------------------------------------------------------
#: the t* window over which the Table 1 convergence study compares resolutions: after the impulsive
#: start (Cd had settled by t* 8 in every D/dx 30 run measured) and before the wall drift lifts the
#: Takeda and incompressible Cd (from t* ~15 at D/dx 30, before they fail at t* 21 and 24.6)
COMMON_WINDOW = (8.0, 14.0)


def window_means(ds, run_id, window=COMMON_WINDOW) -> dict:
    """Cd, its viscous part and the largest density error of one run over ``window`` (NaN where the
    run did not reach the window's end), and the change of the fluid count from the start to the end
    of the run (the outlet lets mass drift, which the density bound also sees)."""
    t, cd = _series(ds, run_id, "cd")
    _, cdv = _series(ds, run_id, "cd_viscous")
    _, err = _series(ds, run_id, "max_density_error")
    _, count = _series(ds, run_id, "n_fluid")
    uniform = _series(ds, run_id, "cd_pressure_uniform")[1] if "cd_pressure_uniform" in ds else np.full(len(t), np.nan)
    inside = (t >= window[0]) & (t <= window[1])
    reached = bool(len(t)) and float(np.nanmax(t)) >= window[1] - 1e-9
    drift = 100.0 * (count[-1] - count[0]) / count[0] if len(count) and count[0] else math.nan
    if not (reached and inside.any()):
        return {"cd_window": math.nan, "cd_viscous_window": math.nan, "max_density_error_window": math.nan,
                "cd_pressure_uniform_window": math.nan, "fluid_count_change_%": drift}
    return {"cd_window": float(np.mean(cd[inside])), "cd_viscous_window": float(np.mean(cdv[inside])),
            "max_density_error_window": float(np.nanmax(err[inside])),
            "cd_pressure_uniform_window": float(np.mean(uniform[inside])), "fluid_count_change_%": drift}


def richardson(resolutions, values, order_range=(0.5, 6.0)) -> tuple[float, float]:
    """(observed order p, extrapolated value) from the three finest rungs of a resolution ladder,
    Richardson extrapolation with the observed order (Roache 1998) for any refinement ratios:
    f(dx) = f0 + C dx^p through three points, dx = 1 / resolution.

    NaN, NaN when the three values are not monotone (oscillatory or divergent convergence) or p falls
    outside ``order_range`` (not in the asymptotic range): then no extrapolated value is claimed.
    """
    pts = sorted((float(r), float(v)) for r, v in zip(resolutions, values, strict=True) if math.isfinite(v))
    if len(pts) < 3:
        return math.nan, math.nan
    (r1, f1), (r2, f2), (r3, f3) = pts[-3:]
    h1, h2, h3 = 1.0 / r1, 1.0 / r2, 1.0 / r3
    d12, d23 = f1 - f2, f2 - f3
    if d23 == 0 or d12 / d23 <= 0:
        return math.nan, math.nan

    def gap(p):  # increasing in p for h1 > h2 > h3
        return (h1**p - h2**p) / (h2**p - h3**p) - d12 / d23

    lo, hi = order_range
    if gap(lo) > 0 or gap(hi) < 0:
        return math.nan, math.nan
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) < 0 else (lo, mid)
    p = 0.5 * (lo + hi)
    c = d23 / (h2**p - h3**p)
    return p, f3 - c * h3**p


def _how_it_ended(r) -> str:
    if r.status != "ok":
        return f"{failure_class(r.status, r.reason)} at t* {r.t_fail:.1f}"
    return "t_end" if str(r.stop_rule).startswith("t_end") else f"steady at t* {r.t_stop:.1f}"


def method_variant(row) -> str:
    """'paper', or the scheme label (sphstudy.schemes.scheme_label) and the options this run sets away
    from the paper's method, e.g. 'surface_clearance=0.25' or 'modern-wall'.

    The paper's method is the default of each option of io.IMPLICIT_DEFAULTS (``config.Numerics``);
    a row without an option (NaN, None, absent) is taken as at the default."""
    from .config import Numerics
    from .io import IMPLICIT_DEFAULTS
    from .schemes import scheme_label

    paper = Numerics()
    label = scheme_label(row)
    changed = [] if label == "paper" else [label]
    for section, key in IMPLICIT_DEFAULTS:
        if section != "numerics":
            continue
        default = getattr(paper, key)
        value = row.get(key, default)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        same = (math.isclose(float(value), float(default)) if isinstance(default, float)
                and isinstance(value, int | float) else value == default)
        if not same:
            changed.append(f"{key}={value:g}" if isinstance(value, float) else f"{key}={value}")
    return ", ".join(changed) or "paper"


def convergence_frame(df):
    """One row per (formula, method variant, resolution) with the change from the next coarser rung of
    the same formula and variant, and one row per (formula, variant) with the observed order and the
    extrapolated window Cd (``richardson``)."""
    import pandas as pd

    paper = reference_table("paper_values").query("item == 'table1'").set_index("viscosity")
    df = df.assign(variant=[method_variant(r) for _, r in df.iterrows()] if len(df) else [])
    rows, extrapolated = [], []
    for visc in ("morris", "shao_lo", "takeda", "incompressible"):
        p_cd, p_cdv = float(paper.loc[visc, "cd_total"]), float(paper.loc[visc, "cd_viscous"])
        of_formula = df[df.viscosity == visc]
        variants = sorted(set(of_formula.variant), key=lambda v: (v != "paper", v)) or ["paper"]
        for variant in variants:
            g = of_formula[of_formula.variant == variant].sort_values("resolution")
            previous = math.nan
            for _, r in g.iterrows():
                rows.append({"viscosity": visc, "variant": variant, "resolution": int(r.resolution),
                             "cd_window": r.cd_window, "change_from_coarser_%": _rel(r.cd_window, previous),
                             "cd_window_vs_paper_%": _rel(r.cd_window, p_cd),
                             "cd_viscous_window": r.cd_viscous_window,
                             "cd_viscous_window_vs_paper_%": _rel(r.cd_viscous_window, p_cdv),
                             "cd_pressure_uniform_window": r.get("cd_pressure_uniform_window", math.nan),
                             "max_density_error_window": r.max_density_error_window,
                             "fluid_count_change_%": r["fluid_count_change_%"], "cd_steady": r.cd,
                             "cd_before_fail": r.cd_before_fail, "cd_paper": p_cd, "cd_viscous_paper": p_cdv,
                             "status": r.status, "ended": _how_it_ended(r), "t_stop": r.t_stop, "wall_s": r.wall_s})
                previous = r.cd_window
            order, cd_inf = richardson(g.resolution, g.cd_window)
            order_v, cdv_inf = richardson(g.resolution, g.cd_viscous_window)
            extrapolated.append({"viscosity": visc, "variant": variant,
                                 "ladder": " ".join(str(int(v)) for v in g.resolution),
                                 "cd_window_ladder": " ".join(f"{v:.3f}" for v in g.cd_window),
                                 "observed_order": order, "cd_extrapolated": cd_inf, "cd_paper": p_cd,
                                 "cd_extrapolated_vs_paper_%": _rel(cd_inf, p_cd),
                                 "viscous_order": order_v, "cd_viscous_extrapolated": cdv_inf,
                                 "cd_viscous_paper": p_cdv,
                                 "cd_viscous_extrapolated_vs_paper_%": _rel(cdv_inf, p_cdv)})
    return pd.DataFrame(rows), pd.DataFrame(extrapolated)


def table1_convergence(fidelity, root, out, window=COMMON_WINDOW):
    """Beyond Table 1: each viscosity formula's Cd against D/dx over one common t* window, the change
    per refinement, the Richardson-extrapolated value, and a figure of both against the paper's."""
    ds, df = study_frame(["viscosity_resolution"], fidelity, root)
    extra = [window_means(ds, r, window) for r in df.run] if len(df) else []
    for key in ("cd_window", "cd_viscous_window", "max_density_error_window", "cd_pressure_uniform_window",
                "fluid_count_change_%"):
        df[key] = [e[key] for e in extra] if extra else []
    rows, extrapolated = convergence_frame(df)
    note = (_fidelity_note("viscosity_resolution", fidelity)
            + f" Window means over t* {window[0]:g}-{window[1]:g} (NaN: the run ended before t* {window[1]:g});"
            " cd_steady is the steady Cd where a steady rule held, cd_before_fail the mean over the 4 t* before"
            " an instability.")
    paths = [_write_table(rows, out / "table1_convergence", f"Table 1 against resolution ({fidelity})", note),
             _write_table(extrapolated, out / "table1_extrapolated",
                          f"Table 1, Richardson extrapolation of the window Cd ({fidelity})",
                          "Observed order and extrapolated value from the three finest rungs (Roache 1998);"
                          " NaN where the three are not monotone or the order is outside 0.5-6.")]
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, visc in enumerate(("morris", "shao_lo", "takeda", "incompressible")):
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
        ax.set_title(f"{title} against resolution ({fidelity}); dashed: paper (D/dx 30)")
    axes[0].legend(fontsize=8, title="filled: steady; open: failed later")
    paths.append(_save_figure(plt, fig, out / "table1_convergence.png"))
    return paths


def ablation_frame(ds, df):
    """One row per ablation run: its scheme label, Cd and parts, the largest density error after t* 2, the
    change of the fluid count, the rest-pressure share of the pressure drag over the last 4 t*, how it
    ended and its cost."""
    import pandas as pd

    rows = []
    for _, r in df.iterrows():
        t, err = _series(ds, r.run, "max_density_error")
        _, count = _series(ds, r.run, "n_fluid")
        _, uniform = _series(ds, r.run, "cd_pressure_uniform")
        after = t > 2.0
        late = t > t[-1] - 4.0
        rows.append({"scheme": method_variant(r), "resolution": int(r.resolution), "status": r.status,
                     "ended": _how_it_ended(r), "cd": r.cd, "cd_pressure": r.cd_pressure, "cd_viscous": r.cd_viscous,
                     "cd_before_fail": r.cd_before_fail,
                     "max_density_error_after_t2": float(np.nanmax(err[after])) if after.any() else math.nan,
                     "fluid_count_change_%": 100.0 * (np.nanmax(np.abs(count[after] - count[0])) / count[0])
                     if after.any() else math.nan,
                     "cd_pressure_uniform": float(np.nanmean(uniform[late])) if late.any() else math.nan,
                     "particle_steps": int(r.particle_steps), "core_s": float(r.wall_s) * float(r.threads)})
    return pd.DataFrame(rows).sort_values(["resolution", "scheme"]).reset_index(drop=True) if rows else \
        pd.DataFrame(rows)


def ablation(fidelity, root, out):
    """Beyond the paper: the modern scheme piece by piece (studies/ablation.py), beside Cd(t)."""
    figure = cd_history_figure("ablation", fidelity, root, out)
    ds, df = study_frame(["ablation"], fidelity, root, run=False)  # cd_history_figure above ran them
    table = _write_table(ablation_frame(ds, df), out / "ablation", f"The modern scheme piece by piece ({fidelity})",
                         _fidelity_note("ablation", fidelity) + " fluid_count_change_%: largest |change| after t* 2.")
    return figure + [table]


BUILDERS = {"table1": table1, "table1_convergence": table1_convergence, "table2": table2, "table3": table3,
            "fig1": fig1, "fig11": fig11, "fig12": fig12, "pareto": pareto, "stability": stability,
            **{k: (lambda name: (lambda f, r, o: cd_history_figure(name, f, r, o)))(k) for k in FIGURE_STUDY},
            "boundary": boundary, "ablation": ablation}


def build(artefact: str, fidelity: str, root: Path, out: Path | None = None, studies=None) -> list[Path]:
    if artefact not in ARTEFACTS and artefact != "all":
        raise ValueError(f"artefact={artefact!r} is not known; allowed: {', '.join(ARTEFACTS)}, all")
    if fidelity not in FIDELITIES:
        raise ValueError(f"fidelity={fidelity!r} is not known; allowed: {', '.join(FIDELITIES)}")
    out = Path(out) if out else Path(root) / "report" / fidelity
    names = ARTEFACTS if artefact == "all" else (artefact,)
    written = []
    for name in names:
        t0 = time.perf_counter()
        if name == "pareto" and studies:
            paths = pareto(fidelity, Path(root), out, studies=studies)
        else:
            paths = BUILDERS[name](fidelity, Path(root), out)
        written += paths
        print(f"sphstudy.report: {name} ({fidelity}) -> {', '.join(str(p) for p in paths)} "
              f"[{time.perf_counter() - t0:.1f} s]", flush=True)
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sphstudy.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("artefact", help=f"one of {', '.join(ARTEFACTS)}, all")
    ap.add_argument("--fidelity", default="quick", help=f"one of {', '.join(FIDELITIES)}")
    ap.add_argument("--root", default="results", help="where run folders live (results/runs/<hash>)")
    ap.add_argument("--out", default=None, help="where artefacts go (default ROOT/report/FIDELITY)")
    ap.add_argument("--studies", default=None,
                    help="pareto only: comma-separated studies to include (default: all eight stages)")
    ap.add_argument("--no-run", action="store_true",
                    help="build from the finished runs only (list the missing ones) instead of running them")
    ap.add_argument("--reference", default=None, metavar="CSV",
                    help="pareto: the reference Cd of each geometry (columns re, domain, side, shift, cd[, source]); "
                         "default: the Richardson limit of each geometry's finest ladder")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a parameter in every case, e.g. --set numerics.force_sampling=instant")
    args = ap.parse_args(argv)
    global RUN_MISSING, OVERRIDES, REFERENCE_FILE
    RUN_MISSING = not args.no_run
    if args.reference is not None and not Path(args.reference).is_file():
        print(f"sphstudy.report: --reference {args.reference!r} is not a file", file=sys.stderr)
        return 2
    REFERENCE_FILE = args.reference
    try:
        overrides = {}
        for text in args.set:
            overrides = with_overrides(overrides, parse_override(text))
        from .config import validate

        for study in load_studies().values():  # a bad override fails here, before any compute
            for cfg in study.cases(args.fidelity if args.fidelity in FIDELITIES else "ci")[:1]:
                validate(with_overrides(cfg, overrides))
    except ValueError as exc:
        print(f"sphstudy.report: {exc}", file=sys.stderr)
        return 2
    OVERRIDES = overrides
    studies = args.studies.split(",") if args.studies else None
    known = load_studies()
    for name in studies or []:
        if name not in known:
            print(f"sphstudy.report: --studies {name!r} is not known; allowed: {', '.join(known)}", file=sys.stderr)
            return 2
    try:
        build(args.artefact, args.fidelity, Path(args.root), args.out, studies=studies)
    except ValueError as exc:
        print(f"sphstudy.report: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
