"""The channel artefact: the benchmark of Schaefer & Turek (1996) against D/dx, its table and its figure."""
from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from ..runfile import in_window
from .analysis import how_it_ended, run_series
from .context import ReportContext

#: the quantities of each benchmark case: the steady one (Re 20) and the periodic one (Re 100)
QUANTITIES = {20.0: ("cd", "cl", "dp"), 100.0: ("cd_max", "cl_max", "strouhal")}


def channel_reference():
    """The reference intervals of Schaefer & Turek (1996), sphstudy/data/channel_reference.csv."""
    import pandas as pd

    with resources.files("sphstudy.data").joinpath("channel_reference.csv").open() as fh:
        return pd.read_csv(fh)


def benchmark_midpoint(ref, re: float, quantity: str) -> float:
    """The midpoint of the reference interval (``channel_reference``'s frame ``ref``) of ``quantity`` at ``re``, or
    NaN where the benchmark gives none."""
    band = ref[(ref.re == float(re)) & (ref.quantity == quantity)]
    return float(0.5 * (band.low.iloc[0] + band.high.iloc[0])) if len(band) else math.nan


def window_values(ds, run_id) -> dict:
    """Over a run's steady window (the last window when the steady rule did not hold): the means of Cd, Cl
    and the front-back pressure difference ``dp_probes`` (and ``dp_surface``, its linear probes' value,
    ``dp_probes_linear``: the surface's, where the Shepard probes read the fluid half's mean), and the largest Cd and
    Cl of their running means over 0.5 t* (the periodic case's amplitudes are read as maxima, as the benchmark
    reports them; the raw force's particle noise would set the maximum otherwise)."""
    from ..steady import running_mean

    r = ds.sel(run=run_id)
    t, cd = run_series(ds, run_id, "cd")
    _, cl = run_series(ds, run_id, "cl")
    dp, dp_surface = (run_series(ds, run_id, key)[1] if key in ds else np.full(len(t), np.nan)
                      for key in ("dp_probes", "dp_probes_linear"))
    sel = in_window(t, float(r["window_start"].values), float(r["window_end"].values), str(r["window_kind"].values))
    if not sel.any():
        return dict.fromkeys(("cd_mean", "cl", "dp", "dp_surface", "cd_max", "cl_max"), math.nan)
    return {"cd_mean": float(np.mean(cd[sel])), "cl": float(np.mean(cl[sel])), "dp": float(np.nanmean(dp[sel])),
            "dp_surface": float(np.nanmean(dp_surface[sel])) if np.isfinite(dp_surface[sel]).any() else math.nan,
            "cd_max": float(np.max(running_mean(t, cd, 0.5)[sel])),
            "cl_max": float(np.max(running_mean(t, cl, 0.5)[sel]))}


def strouhal_of(r) -> dict:
    """St of a run: the whole-period rule's where it held, else the lift's spectral peak
    (sphstudy.steady.lift_spectrum_peak) with its share of the power and the record's 1 / T, and which."""
    if math.isfinite(r.strouhal):
        return {"strouhal": r.strouhal, "strouhal_from": "periodic rule", "strouhal_share": math.nan,
                "strouhal_resolution": math.nan}
    spectral = r.get("strouhal_spectrum", math.nan)  # NaN unless the peak is shedding
    return {"strouhal": spectral, "strouhal_from": "spectrum" if math.isfinite(spectral) else "",
            "strouhal_share": r.get("strouhal_spectrum_share", math.nan),
            "strouhal_resolution": r.get("strouhal_spectrum_resolution", math.nan)}


def channel_frame(ds, df, dual: bool = False):
    """One row per channel run: Re, h/dx, D/dx, Cd (steady answer), Cl, the pressure difference, the largest Cd
    and Cl, St, how it ended and its cost; and per ladder (Re and h/dx, or with ``dual`` Re alone: the h/dx of a
    dual-convergence ladder changes with D/dx) the change of each benchmark quantity from the next coarser D/dx,
    in percent, and the reference interval's midpoint."""
    import pandas as pd

    ref = channel_reference()
    rows = []
    for _, r in df.iterrows():
        w = window_values(ds, r.run)
        rows.append({"re": r.re, "alpha": r.alpha, "resolution": int(r.resolution), "cd": r.cd,
                     "cd_uncertainty": r.cd_uncertainty,
                     "cl": w["cl"], "dp": w["dp"], "dp_surface": w.get("dp_surface", math.nan),
                     "cd_max": w["cd_max"], "cl_max": w["cl_max"],
                     **strouhal_of(r), "status": r.status, "ended": how_it_ended(r), "t_stop": r.t_stop,
                     "wall_s": r.wall_s, "core_s": r.wall_s * float(r.get("threads", 1)),
                     "particle_steps": r.particle_steps})
    out = pd.DataFrame(rows)
    out["ladder"] = "dual" if dual else [f"h/dx {a:g}" for a in out.alpha]
    out = out.sort_values(["re", "ladder", "resolution"]).reset_index(drop=True)
    for re_, keys in QUANTITIES.items():
        for name in out.ladder[out.re == re_].unique():
            ladder = (out.re == re_) & (out.ladder == name)
            for key in keys:
                values = out.loc[ladder, key].to_numpy(dtype=float)
                out.loc[ladder, f"{key}_change_%"] = np.r_[np.nan, 100.0 * np.diff(values) / values[1:]]
        for key in keys:
            midpoint = benchmark_midpoint(ref, re_, key)
            if math.isfinite(midpoint):
                out.loc[out.re == re_, f"{key}_reference"] = midpoint
    return out


def cheapest_near_benchmark(frame, re: float = 20.0, key: str = "cd", tol: float = 0.01) -> str:
    """The sentence naming the cheapest finished run (core-seconds) of ``frame`` (``channel_frame``) at ``re`` whose
    ``key`` lies within ``tol`` (relative) of the midpoint of the benchmark's interval: the cost of a drag good to
    ``tol``."""
    from .tables import cheapest_within

    within = f"{100 * tol:g} %"
    ref_key = f"{key}_reference"
    best = cheapest_within(frame[(frame.re == re) & (frame.status == "ok")], tol, key, ref_key)
    if best is None:
        return f"No run at Re {re:g} has its {key} within {within} of the benchmark."
    return (f"The cheapest run at Re {re:g} with its {key} within {within} of the benchmark's "
            f"{best[ref_key]:.3f}: D/dx {best.resolution:g}, {best.ladder}, {key} {best[key]:.3f}, "
            f"{best.core_s:.0f} core-seconds.")


def channel(ctx: ReportContext, study: str = "channel") -> list[Path]:
    """The channel study (or ``study="channel_dual"``, its dual-convergence ladder): the table, then the benchmark
    quantities against D/dx with the reference bands."""
    from .figures import _plt, save_figure
    from .tables import write_table

    dual = study == "channel_dual"
    ds, df = ctx.study_frame([study])
    if ds is None or not len(df):
        frame = None
    else:
        frame = channel_frame(ds, df, dual=dual)
    note = (f"{ctx.fidelity} fidelity.  Cd, Cl on the mean inflow velocity U and D; dp = p(front) - p(back) of the "
            "cylinder over rho U^2 (probes at -0.5 D and +0.5 D from the centre; dp Shepard averages, dp_surface the "
            "linear moving-least-squares values, which extrapolate to the surface); '_change_%' is the change from the "
            "next coarser D/dx; '_reference' the midpoint of the interval of Schaefer & Turek (1996).  St from the "
            "whole-period rule where it held, else ('spectrum') the largest peak of the lift's spectrum over the "
            "second half of the record where it is shedding (Fisher's g test: noise would give so large a peak less "
            "than 1 % of the time; and at least 4 periods in the record), with the share of the power below St 1 "
            "near the peak and 1 / T, the frequency resolution." + (
                "  " + cheapest_near_benchmark(frame) if frame is not None else ""))
    import pandas as pd

    title = "Cylinder in a channel (Schaefer & Turek 1996)" + (", dual-convergence ladder" if dual else "")
    paths = [write_table(frame if frame is not None else pd.DataFrame(), ctx.out / study, title, note)]
    plt = _plt()
    ref = channel_reference()
    panels = [(20.0, "cd", "Cd (Re 20)"), (20.0, "cl", "Cl (Re 20)"), (20.0, "dp", "dp / (rho U^2) (Re 20)"),
              (100.0, "strouhal", "St (Re 100)"), (100.0, "cd_max", "max Cd (Re 100)"),
              (100.0, "cl_max", "max Cl (Re 100)")]
    fig, axes = plt.subplots(2, 3, figsize=(10, 5.5))
    for ax, (re_, key, title) in zip(axes.ravel(), panels, strict=True):
        band = ref[(ref.re == re_) & (ref.quantity == key)]
        if len(band):
            ax.axhspan(band.low.iloc[0], band.high.iloc[0], color="tab:green", alpha=0.3, label="Schaefer & Turek")
        if frame is not None:
            ok = frame[(frame.re == re_) & (frame.status == "ok")]
            for (name, sel), style in zip(ok.groupby("ladder"), ("o-k", "s--C0", "^:C1"), strict=False):
                ax.plot(sel.resolution, sel[key], style, label=f"sphstudy (modern), {name}")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("D / dx")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    paths.append(save_figure(plt, fig, ctx.out / f"{study}.png"))
    return paths
