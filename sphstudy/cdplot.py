"""The Cd(t*) figure of one run (cd.png beside its run file): total, pressure and viscous parts, and
the window the steady answer was averaged over."""
from __future__ import annotations

import math
import os
from pathlib import Path


def plot_cd(path: Path, series: dict, title: str = "", window: tuple | None = None, cd: float | None = None) -> None:
    """Cd(t*) total, pressure and viscous, into a PNG (matplotlib Agg)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), dpi=110)
    ax = fig.add_subplot()
    t = series["t"]
    ax.plot(t, series["cd"], label="Cd", color="k")
    ax.plot(t, series["cd_pressure"], label="Cd pressure", color="tab:blue", lw=1)
    ax.plot(t, series["cd_viscous"], label="Cd viscous", color="tab:orange", lw=1)
    if window is not None and all(math.isfinite(x) for x in window):
        ax.axvspan(*window, color="0.9", zorder=0, label="steady window")
    if cd is not None and math.isfinite(cd):
        ax.axhline(cd, color="k", ls="--", lw=0.8)
    ax.set_xlabel("t* = t U / D")
    ax.set_ylabel("drag coefficient")
    ax.set_title(title, fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = Path(path).with_name(f".{Path(path).name}.{os.getpid()}.tmp.png")
    fig.savefig(tmp)
    os.replace(tmp, path)
