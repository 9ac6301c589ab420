"""Reductions: a study's runs (the collected dataset and its summary DataFrame) to the numbers and
frames the tables and figures show, with no file output and no plotting."""
from __future__ import annotations

import math

import numpy as np

from .paper import TARGET_CD_RE60, VISCOSITIES, paper_expectation, paper_table, reference_table

#: the t* window over which the Table 1 convergence study compares resolutions: after the impulsive
#: start (Cd had settled by t* 8 in every D/dx 30 run measured) and before the wall drift lifts the
#: Takeda and incompressible Cd (from t* ~15 at D/dx 30, before they fail at t* 21 and 24.6)
COMMON_WINDOW = (8.0, 14.0)

#: the columns that make two runs the same geometry and flow (their converged Cd is the same number)
GEOMETRY = ("re", "domain", "side", "shift")
#: the columns that make two runs of one geometry the same method (a resolution ladder)
METHOD = ("kernel", "viscosity", "eos", "alpha", "beta", "lam", "wall", "open_boundary", "density", "integrator",
          "start")


# -- one run ------------------------------------------------------------------------------------------------
def run_series(ds, run_id, key="cd"):
    """(t*, ``key``) of one run of the collected dataset, its recorded samples only."""
    r = ds.sel(run=run_id)
    n = int(r["n_samples"].values)
    return r["t"].values[:n], r[key].values[:n]


def relative_difference(ours, theirs):
    """100 (ours - theirs) / theirs, in percent; NaN where ``theirs`` is zero or not finite."""
    return 100.0 * (ours - theirs) / theirs if theirs and math.isfinite(theirs) else math.nan


def failure_class(status, reason):
    """'ok', or the class of a run's failure: the part of its stop reason before the colon
    ('clumping', 'nan', 'density', ...; sphstudy.run's stability checks)."""
    if status == "ok":
        return "ok"
    return str(reason).split(":")[0]


def how_it_ended(r) -> str:
    """How a summary row's run ended, for a reader: 'steady at t* 22.6 (mean rule)', 't_end reached, not steady',
    or 'unstable at t* 10.2 (clumping)'.  A run that reached t_end before the steady rule held is never called
    steady, whatever Cd it shows."""
    if r.status != "ok":
        return f"unstable at t* {r.t_fail:.1f} ({failure_class(r.status, r.reason)})"
    rule = str(r.stop_rule)
    if rule.startswith("t_end"):
        return "t_end reached, not steady"
    return f"steady at t* {r.t_stop:.1f} ({rule.split(':')[0]} rule)"


def scheme_label_of(row) -> str:
    """The scheme label of a row's slots (sphstudy.schemes.scheme_label: 'paper', 'modern', 'modern-wall')."""
    from ..schemes import scheme_label

    return scheme_label(row)


def refinement_levels(row) -> int:
    """refinement.levels of a summary row: 1 (one lattice) where the row has none."""
    levels = row.get("refinement_levels", 1)
    return int(levels) if isinstance(levels, int | float | np.number) and math.isfinite(levels) else 1


def method_variant(row) -> str:
    """'paper', or the scheme label (sphstudy.schemes.scheme_label) and the options this run sets away
    from its scheme, e.g. 'surface_clearance=0.25', 'modern-wall' or 'modern, delta_form=molteni'.

    An option's reference is the setting of the label's bundle (``scheme=modern`` sets delta_form=antuono),
    else the paper's default of store.IMPLICIT_DEFAULTS (``config.Numerics``); a row without an option (NaN,
    None, absent) is taken as at the paper's default."""
    from ..config import Numerics
    from ..schemes import BUNDLES
    from ..store import IMPLICIT_DEFAULTS

    paper = Numerics()
    label = scheme_label_of(row)
    changed = [] if label == "paper" else [label]
    bundle = BUNDLES["modern" if label.startswith("modern") else "paper"]["numerics"]
    shifted = row.get("regularisation") == "shift"
    for section, key in IMPLICIT_DEFAULTS:
        if section != "numerics" or (key.startswith("shift_") and not shifted):  # the shift's options need a shift
            continue
        default = bundle.get(key, getattr(paper, key))
        value = row.get(key, default)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        same = (math.isclose(float(value), float(default)) if isinstance(default, float)
                and isinstance(value, int | float) else value == default)
        if not same:
            changed.append(f"{key}={value:g}" if isinstance(value, float) else f"{key}={value}")
    beta = row.get("beta")
    if label.startswith("modern") and isinstance(beta, int | float) and math.isfinite(beta) and beta != BUNDLES[
            "modern"]["beta"]:
        changed.append(f"beta={beta:g}")  # the modern bundle runs without a background pressure
    if refinement_levels(row) > 1:
        changed.append(f"refinement.levels={refinement_levels(row)}")
    return ", ".join(changed) or "paper"


def window_means(ds, run_id, window=COMMON_WINDOW) -> dict:
    """Cd, its viscous part and the largest density error of one run over ``window`` (NaN where the
    run did not reach the window's end), and the change of the fluid count from the start to the end
    of the run (the outlet lets mass drift, which the density bound also sees)."""
    t, cd = run_series(ds, run_id, "cd")
    _, cdv = run_series(ds, run_id, "cd_viscous")
    _, err = run_series(ds, run_id, "max_density_error")
    _, count = run_series(ds, run_id, "n_fluid")
    uniform = (run_series(ds, run_id, "cd_pressure_uniform")[1] if "cd_pressure_uniform" in ds
               else np.full(len(t), np.nan))
    inside = (t >= window[0]) & (t <= window[1])
    reached = bool(len(t)) and float(np.nanmax(t)) >= window[1] - 1e-9
    drift = 100.0 * (count[-1] - count[0]) / count[0] if len(count) and count[0] else math.nan
    if not (reached and inside.any()):
        return {"cd_window": math.nan, "cd_viscous_window": math.nan, "max_density_error_window": math.nan,
                "cd_pressure_uniform_window": math.nan, "fluid_count_change_%": drift}
    return {"cd_window": float(np.mean(cd[inside])), "cd_viscous_window": float(np.mean(cdv[inside])),
            "max_density_error_window": float(np.nanmax(err[inside])),
            "cd_pressure_uniform_window": float(np.mean(uniform[inside])), "fluid_count_change_%": drift}


def with_window_means(ds, df, window=COMMON_WINDOW):
    """``df`` with the columns of ``window_means`` of each of its runs added (in place, and returned)."""
    extra = [window_means(ds, r, window) for r in df.run] if len(df) else []
    for key in ("cd_window", "cd_viscous_window", "max_density_error_window", "cd_pressure_uniform_window",
                "fluid_count_change_%"):
        df[key] = [e[key] for e in extra] if extra else []
    return df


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


# -- the paper's tables -----------------------------------------------------------------------------------
def table1_frame(df):
    """Paper Table 1 (Section 4.2.3) beside ours: total and viscous Cd of each viscosity formula, the
    paper's values and the relative differences, with the run's pressure part, status and cost."""
    import pandas as pd

    paper = paper_table("table1").set_index("viscosity")
    rows = []
    for visc in VISCOSITIES:
        r = df[df.viscosity == visc]
        cd = float(r.cd.iloc[0]) if len(r) else math.nan
        cdv = float(r.cd_viscous.iloc[0]) if len(r) else math.nan
        p_cd, p_cdv = float(paper.loc[visc, "cd_total"]), float(paper.loc[visc, "cd_viscous"])
        rows.append({"viscosity": visc, "cd": cd, "cd_paper": p_cd, "cd_diff_%": relative_difference(cd, p_cd),
                     "cd_viscous": cdv, "cd_viscous_paper": p_cdv,
                     "cd_viscous_diff_%": relative_difference(cdv, p_cdv),
                     "cd_pressure": float(r.cd_pressure.iloc[0]) if len(r) else math.nan,
                     "cd_before_fail": float(r.cd_before_fail.iloc[0]) if len(r) else math.nan,
                     "cd_viscous_before_fail": float(r.cd_viscous_before_fail.iloc[0]) if len(r) else math.nan,
                     "status": r.status.iloc[0] if len(r) else "missing",
                     "ended": how_it_ended(r.iloc[0]) if len(r) else "missing",
                     "t_stop": float(r.t_stop.iloc[0]) if len(r) else math.nan,
                     "wall_s": float(r.wall_s.iloc[0]) if len(r) else math.nan})
    return pd.DataFrame(rows)


def table2_frame(df):
    """Paper Table 2 (Section 4.2.6) beside ours: Cd against the side of the square domain, plus the
    rectangular shape and the shifted cylinder, against the paper's value and against its Re 60 target."""
    import pandas as pd

    paper = reference_table("paper_values")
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
                     "diff_vs_paper_%": relative_difference(r.cd, p_cd),
                     "diff_vs_1.41_%": relative_difference(r.cd, TARGET_CD_RE60) if r.re == 60 else math.nan,
                     "cd_before_fail": r.cd_before_fail, "status": r.status, "ended": how_it_ended(r),
                     "t_stop": r.t_stop, "wall_s": r.wall_s})
    return pd.DataFrame(rows)


def table3_frame(df, tol=0.02, ladders: dict | None = None):
    """Paper Table 3, computed: for each Re the smallest D/dx on the ladder from which every step to the next
    finer rung, up to the finest, changes the steady Cd by less than ``tol`` (relative): a ladder that holds
    from 8 to 12 and then moves by 14 % (the modern scheme at Re 200) has not converged at 8.  ``ladders``
    {Re: the study's D/dx values}: two rungs are compared only when they are neighbours on it (a failed or
    missing rung between them breaks the ladder there); without it, neighbours among the finished rungs."""
    import pandas as pd

    paper = paper_table("table3").set_index("re")
    rows = []
    for re, every in df.groupby("re"):
        failed = every[every.status != "ok"].sort_values("resolution")
        group = every[every.status == "ok"]
        g = group.sort_values("resolution")
        res, cds = g.resolution.to_numpy(), g.cd.to_numpy()
        chosen = math.nan
        full = sorted(float(v) for v in (ladders or {}).get(re, res))
        holds = []
        for k in range(len(res) - 1):
            neighbours = not (float(res[k]) in full and float(res[k + 1]) in full and (
                full.index(float(res[k + 1])) != full.index(float(res[k])) + 1))
            holds.append(neighbours and abs(cds[k] - cds[k + 1]) < tol * abs(cds[k + 1]))
        for k in range(len(holds)):
            if all(holds[k:]):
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


def convergence_frame(df):
    """One row per (formula, method variant, resolution) with the change from the next coarser rung of
    the same formula and variant, and one row per (formula, variant) with the observed order and the
    extrapolated window Cd (``richardson``)."""
    import pandas as pd

    rel = relative_difference
    paper = paper_table("table1").set_index("viscosity")
    df = df.assign(variant=[method_variant(r) for _, r in df.iterrows()] if len(df) else [])
    rows, extrapolated = [], []
    for visc in VISCOSITIES:
        p_cd, p_cdv = float(paper.loc[visc, "cd_total"]), float(paper.loc[visc, "cd_viscous"])
        of_formula = df[df.viscosity == visc]
        variants = sorted(set(of_formula.variant), key=lambda v: (v != "paper", v)) or ["paper"]
        for variant in variants:
            g = of_formula[of_formula.variant == variant].sort_values("resolution")
            previous = math.nan
            for _, r in g.iterrows():
                rows.append({"viscosity": visc, "variant": variant, "resolution": int(r.resolution),
                             "cd_window": r.cd_window, "change_from_coarser_%": rel(r.cd_window, previous),
                             "cd_window_vs_paper_%": rel(r.cd_window, p_cd),
                             "cd_viscous_window": r.cd_viscous_window,
                             "cd_viscous_window_vs_paper_%": rel(r.cd_viscous_window, p_cdv),
                             "cd_pressure_uniform_window": r.get("cd_pressure_uniform_window", math.nan),
                             "max_density_error_window": r.max_density_error_window,
                             "fluid_count_change_%": r["fluid_count_change_%"], "cd_steady": r.cd,
                             "cd_before_fail": r.cd_before_fail, "cd_paper": p_cd, "cd_viscous_paper": p_cdv,
                             "status": r.status, "ended": how_it_ended(r), "t_stop": r.t_stop, "wall_s": r.wall_s})
                previous = r.cd_window
            order, cd_inf = richardson(g.resolution, g.cd_window)
            order_v, cdv_inf = richardson(g.resolution, g.cd_viscous_window)
            extrapolated.append({"viscosity": visc, "variant": variant,
                                 "ladder": " ".join(str(int(v)) for v in g.resolution),
                                 "cd_window_ladder": " ".join(f"{v:.3f}" for v in g.cd_window),
                                 "observed_order": order, "cd_extrapolated": cd_inf, "cd_paper": p_cd,
                                 "cd_extrapolated_vs_paper_%": rel(cd_inf, p_cd),
                                 "viscous_order": order_v, "cd_viscous_extrapolated": cdv_inf,
                                 "cd_viscous_paper": p_cdv,
                                 "cd_viscous_extrapolated_vs_paper_%": rel(cdv_inf, p_cdv)})
    return pd.DataFrame(rows), pd.DataFrame(extrapolated)


# -- beyond the paper -------------------------------------------------------------------------------------
def geometry_references(df, user=None, converged_tol: float = 0.01) -> dict:
    """{(re, domain, side, shift): (reference Cd, source)}: the user's table where it has the geometry, else
    from that geometry's finest ladder (one method, three or more resolutions of finished runs): its
    observed-order Richardson limit (``richardson``) where the extrapolation stays within twice the ladder's
    last change (a larger one is not in the asymptotic range: a ladder still climbing at order 0.7 put its
    "limit" 45 % above its finest rung), else its finest rung where the last two changes are both below
    ``converged_tol`` (a ladder converged to within its own noise, which Richardson cannot extrapolate).
    A geometry with neither has no reference: a periodic 8D box's converged Cd differs from the unbounded
    flow's by more than the errors being ranked, so literature values of the unbounded flow are no reference
    for it."""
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
            rungs = list(ladder.index)
            values = list(ladder.values)
            labels = dict(zip(method_cols, method if isinstance(method, tuple) else (method,), strict=True))
            name = f"{labels.get('kernel')}/{labels.get('viscosity')}/{scheme_label_of(labels)}"
            listed = ",".join(str(int(r)) for r in rungs)
            last_change = abs(values[-1] - values[-2])
            _, limit = richardson(rungs, values)
            changes = [abs(values[k] - values[k - 1]) / abs(values[k]) for k in (-1, -2)]
            if math.isfinite(limit) and abs(limit - values[-1]) <= 2.0 * last_change:
                found = (limit, f"Richardson limit of {name} at D/dx {listed}")
            elif max(changes) < converged_tol:
                found = (values[-1], f"D/dx {int(rungs[-1])} of {name} (D/dx {listed}: the last two changes "
                                     f"below {100 * converged_tol:g} %)")
            else:
                continue
            if best is None or max(rungs) > best[0]:
                best = (max(rungs), *found)
        if best is not None:
            refs[key] = (best[1], best[2])
    return refs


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
                     "levels": refinement_levels(r),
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


def stability_frame(ds, df):
    """One row per run of the stability study: its parameters, outcome, failure class and time, the
    steady Cd and the mean Cd over its last 2 t*, beside what the paper says (``paper_expectation``)."""
    import pandas as pd

    rows = []
    for _, r in df.iterrows():
        t, cd = run_series(ds, r.run)
        end = t[-1]
        before = cd[t > end - 2.0]
        rows.append({"run": r.run, "kernel": r.kernel, "viscosity": r.viscosity, "eos": r.eos, "alpha": r.alpha,
                     "beta": r.beta, "lam": r.lam, "resolution": r.resolution, "re": r.re, "status": r.status,
                     "failure": failure_class(r.status, r.reason), "t_fail": r.t_fail, "t_stop": r.t_stop,
                     "cd": r.cd, "cd_before_end": float(np.nanmean(before)) if len(before) else math.nan,
                     "paper": paper_expectation(r), "reason": r.reason})
    return pd.DataFrame(rows)


def boundary_frame(ds, df):
    """One row per run of the wall- and outlet-density study: Cd, its viscous part, the paper's Morris Cd,
    the largest density error after t* 2 and the change of the fluid count over the run."""
    import pandas as pd

    paper = paper_table("table1").query("viscosity == 'morris'")
    rows = []
    for _, r in df.iterrows():
        t, err = run_series(ds, r.run, "max_density_error")
        _, count = run_series(ds, r.run, "n_fluid")
        after_start = t > 2.0  # the impulsive start puts ~0.1 on every run in the first t*
        err_after = float(np.nanmax(err[after_start])) if after_start.any() else math.nan
        rows.append({"body_density": r.body_density, "outflow_density": r.outflow_density, "resolution": r.resolution,
                     "cd": r.cd, "cd_viscous": r.cd_viscous, "cd_before_fail": r.cd_before_fail,
                     "cd_paper": float(paper.cd_total.iloc[0]),
                     "max_density_error_after_t2": err_after,
                     "fluid_count_change_%": 100.0 * (count[-1] - count[0]) / count[0],
                     "status": r.status, "ended": how_it_ended(r), "t_stop": r.t_stop, "wall_s": r.wall_s})
    return pd.DataFrame(rows)
