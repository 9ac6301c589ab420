"""Publishing: the artefacts of both schemes at one fidelity as docs/results.md and docs/figures/, stamped with
the commit, the machine, the thread count and the date (``python -m sphstudy.report all --publish docs``)."""
from __future__ import annotations

import math
import platform
import shutil
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from ..runfile import provenance
from .analysis import table1_frame, table2_frame, table3_frame
from .context import ReportContext, parse_override

#: the schemes published side by side, as the --set overrides that make each
SCHEMES = {"paper": {}, "modern": parse_override("scheme=modern")}

#: the figures published for each scheme, in order (the channel is the modern scheme's alone)
FIGURES = ("fig1", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "fig11", "fig12", "pareto", "stability",
           "ablation", "channel")

#: artefacts that compare the schemes within themselves (the ablation switches each piece of one scheme
#: toward the other): built once, without a scheme's overrides, which would make every case the same run
BOTH_SCHEMES = ("ablation", "pareto")
#: of those, the artefacts built from both schemes' runs together (one reference per geometry for both)
JOINT = ("pareto",)

#: a published PNG larger than this is saved again at a lower resolution
MAX_PNG_BYTES = 300_000


def machine() -> str:
    """The CPU model and core count of this machine."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{model}, {os.cpu_count()} cores"


def _cell(value, digits=3) -> str:
    return f"{value:.{digits}g}" if isinstance(value, float) and math.isfinite(value) else (
        "" if isinstance(value, float) else str(value))


def _markdown(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]
    return lines + [""]


def table1_side_by_side(frames: dict, title: str) -> list[str]:
    """Table 1 with the paper's value, the paper scheme's and the modern scheme's, row by row (empty when no
    frame holds the viscosity study)."""
    t1 = {s: table1_frame(df[df.study == "viscosity"]).set_index("viscosity") for s, df in frames.items()
          if "viscosity" in df.study.values}
    if not t1:
        return []
    lines = [f"### {title}", ""]
    rows = []
    for visc in next(iter(t1.values())).index:
        row = [visc, float(next(iter(t1.values())).loc[visc, "cd_paper"])]
        for s in SCHEMES:
            r = t1[s].loc[visc] if s in t1 else None
            row += [r.cd if r is not None else math.nan, r.ended if r is not None else "not run"]
        rows.append(row)
    return lines + _markdown(["viscosity", "Cd paper", "Cd paper scheme", "how it ended", "Cd modern",
                              "how it ended"], rows)


def side_by_side(frames: dict, ladders: dict | None = None) -> list[str]:
    """Tables 1-3 with the paper's value, the paper scheme's and the modern scheme's, row by row; a cell says
    how its run ended, and 'not run' where the run is missing (``ladders``: {scheme: Table 3's ladders})."""
    ladders = ladders or {}
    lines = ["## Tables 1-3: the paper, its scheme, the modern scheme", ""]
    lines += table1_side_by_side(frames, "Table 1: viscosity formulas (Re 60, square 8 D)")
    t2 = {s: table2_frame(df[df.study == "domain"]) for s, df in frames.items() if "domain" in df.study.values}
    if not t2:
        lines += ["### Table 2: domain shape and size", "", "No run of the domain study has finished at this fidelity.",
                  ""]
    else:
        lines += ["### Table 2: domain shape and size", ""]
        keys = ["re", "domain", "side", "shift"]
        base = next(iter(t2.values()))
        rows = []
        for _, b in base.iterrows():
            row = [b.re, b.domain, b.side, b["shift"], b.cd_paper]
            for s in SCHEMES:
                f = t2.get(s)
                m = f[(f[keys] == b[keys]).all(axis=1)] if f is not None else f
                row += ([m.cd.iloc[0], m.ended.iloc[0]] if m is not None and len(m) else [math.nan, "not run"])
            rows.append(row)
        lines += _markdown(["Re", "domain", "side / D", "shift / D", "Cd paper", "Cd paper scheme", "how it ended",
                            "Cd modern", "how it ended"], rows)
    t3 = {s: table3_frame(df[df.study == "reynolds"], ladders=ladders.get(s)).set_index("re")
          for s, df in frames.items() if "reynolds" in df.study.values}
    if t3:
        lines += ["### Table 3: the D/dx from which every finer step changes Cd by less than 2 %", ""]
        rows = []
        for re in sorted(set().union(*(f.index for f in t3.values()))):
            first = next(f for f in t3.values() if re in f.index)
            row = [re, first.loc[re, "resolution_paper"]]
            for s in SCHEMES:
                f = t3.get(s)
                if f is None or re not in f.index:
                    row += ["not run", "", ""]
                    continue
                r = f.loc[re]
                row += [r.resolution if math.isfinite(r.resolution) else "not converged", r.cd_ladder,
                        r.failed or ""]
            rows.append(row)
        lines += _markdown(["Re", "D/dx paper", "D/dx paper scheme", "Cd ladder", "failed rungs", "D/dx modern",
                            "Cd ladder", "failed rungs"], rows)
    return lines


def paper_fidelity_table1(root: Path, work: Path) -> list[str]:
    """Table 1 from the finished runs at the paper's fidelity (D/dx 30, t* 60 or the steady rule), both
    schemes; nothing is run here, and a missing run shows as 'not run'."""
    frames = {}
    for scheme, overrides in SCHEMES.items():
        ctx = ReportContext(root, "paper", work / f"paper-{scheme}", run_missing=False, overrides=overrides)
        _, df = ctx.study_frame(["viscosity"])
        if df is not None and len(df):
            frames[scheme] = df
    if not frames:
        return []
    return table1_side_by_side(frames, "Table 1 at the paper's fidelity (D/dx 30, t* 60 or the steady rule)")


def _copy_png(src: Path, dst: Path) -> Path:
    """Copy a figure, subsampled by 2 in each direction until it is under MAX_PNG_BYTES."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    step = 1
    while dst.stat().st_size > MAX_PNG_BYTES and step < 8:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        step *= 2
        plt.imsave(dst, plt.imread(src)[::step, ::step])
    return dst


def publish(root: Path, fidelity: str, docs: Path, run_missing: bool = False) -> Path:
    """Build every artefact under both schemes (running what is missing when ``run_missing``), copy the
    figures to ``docs``/figures/<scheme>-<artefact>.png and write ``docs``/results.md; returns its path."""
    from .artefacts import BUILDERS

    t0 = time.perf_counter()
    prov = provenance()  # before anything is written: the stamp is of the code, not of the new figures
    docs = Path(docs)
    figures = docs / "figures"
    work = Path(tempfile.mkdtemp(prefix="sphstudy-publish-"))
    frames, ladders, images, runs, threads = {}, {}, [], 0, set()
    contexts = {scheme: ReportContext(Path(root), fidelity, work / scheme, run_missing=run_missing,
                                      overrides=overrides) for scheme, overrides in SCHEMES.items()}
    for scheme, ctx in contexts.items():
        # each table's study on its own: a run two studies share (the base case is in all three) must count
        # in each, not only in the first that collected it
        parts = [ctx.study_frame([name])[1] for name in ("viscosity", "domain", "reynolds")]
        frames[scheme] = pd.concat([part for part in parts if len(part)] or parts[:1], ignore_index=True)
        ladders[scheme] = ctx.ladders("reynolds")
        for name in FIGURES:
            if (name == "channel" and scheme != "modern") or (name in BOTH_SCHEMES and scheme != "paper"):
                continue
            try:
                others = tuple(c for s, c in contexts.items() if s != scheme)
                paths = BUILDERS[name](ctx, also=others) if name in JOINT else BUILDERS[name](ctx)
            except Exception as exc:  # noqa: BLE001 - an artefact without runs is left out, and said so
                print(f"sphstudy.report: publish: {scheme} {name} left out: {exc}", flush=True)
                continue
            for path in paths:
                if path.suffix == ".png":
                    label = "both" if name in BOTH_SCHEMES else scheme
                    images.append((label, name, _copy_png(path, figures / f"{label}-{path.name}")))
        every = ctx.collected()
        if every is not None:
            runs = max(runs, int(every.sizes["run"]))
            threads |= {int(t) for t in every["threads"].values if math.isfinite(t)}
    # a published figure this build no longer writes (an artefact renamed, or left out for want of runs) would
    # stay beside the new ones and read as current: only the <scheme>-<artefact>.png names publish owns go
    written = {path.name for _, _, path in images}
    for stale in sorted(figures.glob("*-*.png")) if figures.is_dir() else []:
        if stale.name.split("-", 1)[0] in (*SCHEMES, "both") and stale.name not in written:
            stale.unlink()
    paper_table1 = paper_fidelity_table1(Path(root), work) if fidelity != "paper" else []
    shutil.rmtree(work, ignore_errors=True)
    dirty = " (with local changes)" if prov["git_dirty"] == "true" else ""
    lines = ["# Results", "",
             f"Built by `python -m sphstudy.report all --fidelity {fidelity} --publish {docs}` from the {runs} run "
             f"files under `{root}`, commit {prov['git_commit'][:12]}{dirty}, "
             f"on {machine()}, runs with {', '.join(str(t) for t in sorted(threads)) or '?'} Numba thread(s) each, "
             f"{datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}, in {time.perf_counter() - t0:.0f} s.  "
             "A cell without a number is a run that is missing or ended unstable; 'how it ended' says which.", ""]
    lines += side_by_side(frames, ladders)
    lines += paper_table1
    lines += ["## Figures", ""]
    for scheme, name, path in images:
        title = f"{name}, both schemes" if scheme == "both" else f"{name}, {scheme} scheme"
        lines += [f"### {title}", "", f"![{name} ({scheme})](figures/{path.name})", ""]
    out = docs / "results.md"
    out.write_text("\n".join(lines))
    return out
