"""A run's result and its netCDF file: the run.nc dataset, the snapshot file, and reading them back.

``run.nc`` holds the time series along ``sample`` (coordinate ``t`` = t*), the swept parameters as
scalar coordinates, and flat attributes (config, derived values, status, steady answer, cost,
versions, ``physics_version``, ``complete = 1``).
"""
from __future__ import annotations

import functools
import json
import math
import os
import socket
import subprocess
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from .store import PHYSICS_VERSION, RUN_FILE, SNAPSHOT_FILE, config_hash, config_yaml

#: units of the run.SERIES variables (nondimensional: D = U = rho0 = 1); '1' where dimensionless
UNITS = {
    "t": "1", "cd": "1", "cd_pressure": "1", "cd_viscous": "1", "cl": "1", "cl_pressure": "1", "cl_viscous": "1",
    "cd_pressure_uniform": "1",
    "max_density_error": "1", "kinetic_energy": "rho0 U^2 D^2", "n_fluid": "1", "dt": "D/U", "penetration": "dx",
    "min_pair_ratio": "1", "mass_flux_in": "rho0 U D", "mass_flux_out": "rho0 U D",
}


#: per-run scalar attributes that summary() and collect() read
STEADY_KEYS = ("cd", "cd_uncertainty", "strouhal", "cl_amplitude")


@functools.lru_cache(maxsize=1)
def provenance() -> dict:
    """Host, package versions, git commit and dirty flag of the code that runs ('unknown' if no git)."""
    from importlib import metadata

    out = {"host": socket.gethostname()}
    for pkg in ("sphstudy", "numba", "numpy", "xarray", "netCDF4"):
        try:
            out[f"version_{pkg.lower()}"] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[f"version_{pkg.lower()}"] = "unknown"
    src = Path(__file__).resolve().parent
    commit, dirty = "unknown", "unknown"
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=src, capture_output=True, text=True, timeout=10,
                                check=True).stdout.strip() or "unknown"
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=src,
                                capture_output=True, text=True, timeout=20, check=True).stdout
        dirty = "true" if status.strip() else "false"
    except (OSError, subprocess.SubprocessError):
        pass
    out.update(git_commit=commit, git_dirty=dirty)
    return out


def _attr(value):
    """A netCDF-safe flat attribute value: str, int or float."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if value is None:
        return "none"
    if isinstance(value, str):
        return value
    return json.dumps(value if not isinstance(value, tuple) else list(value))


# -- the run file ---------------------------------------------------------------------------------------
def steady_window(result, config: dict) -> tuple[float, float, str]:
    """The t* window over which the steady means are taken, and which side is closed.

    'periodic' windows are [start, end) (whole lift periods, run.steady_state), the others (start, end]
    (the running mean, or the last ``steady.window`` of t* when no steady state was found).
    """
    st = result.steady or {}
    if "window" in st:
        start, end = (float(x) for x in st["window"])
        kind = "periodic" if "periodic" in str(st.get("rule", "")) else "mean"
        return start, end, kind
    w = float(config["steady"]["window"])
    return float(result.t_stop) - w, float(result.t_stop), "last"


def in_window(t, start: float, end: float, kind: str):
    t = np.asarray(t)
    return (t >= start) & (t < end) if kind == "periodic" else (t > start) & (t <= end)


def run_dataset(case, result, resumed_from: float | None = None):
    """The xarray Dataset of one run (see the module docstring)."""
    import xarray as xr

    from .config import SWEPT
    from .observers import RING_SERIES, SERIES

    series = result.series
    n = len(series["t"])
    data_vars = {}
    for name, values in series.items():
        if name == "t":
            continue
        data_vars[name] = ("sample", np.asarray(values, dtype=float),
                           {"long_name": SERIES.get(name, RING_SERIES.get(name, name)),
                            "units": UNITS.get(name, "1")})
    coords = {"t": ("sample", np.asarray(series["t"], dtype=float), {"long_name": SERIES["t"], "units": "1"}),
              "sample": np.arange(n)}
    for key in SWEPT:
        coords[key] = ((), case.config[key])
    ds = xr.Dataset(data_vars, coords=coords)
    start, end, kind = steady_window(result, case.config)
    st = result.steady or {}
    attrs = {
        "title": "sphstudy WCSPH cylinder run",
        "config_yaml": config_yaml(case.config),
        "config_hash": config_hash(case.config),
        "physics_version": PHYSICS_VERSION,
        "status": result.status, "reason": result.reason, "stop_rule": result.stop_rule,
        "t_stop": float(result.t_stop), "t_fail": float(result.t_fail),
        "steady_rule": str(st.get("rule", "none")),
        **{f"steady_{k}": float(st.get(k, math.nan)) for k in STEADY_KEYS},
        "window_start": start, "window_end": end, "window_kind": kind,
        "wall_s": float(result.wall_s), "compile_s": float(result.compile_s),
        "particle_steps": int(result.particle_steps), "steps": int(result.steps),
        "n_particles": int(result.n_particles), "threads": int(result.threads),
        "resumed_from_t": math.nan if resumed_from is None else float(resumed_from),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    attrs.update({f"estimate_{k}": float(v) for k, v in (result.cost or {}).items()})
    attrs.update({f"derived_{k}": _attr(v) for k, v in case.derived().items()})
    attrs.update({f"scene_{k}": _attr(v) for k, v in (result.scene or {}).items()})
    attrs.update(provenance())
    attrs["complete"] = 1
    ds.attrs = {k: _attr(v) for k, v in attrs.items()}
    return ds


def write_netcdf_atomic(ds, path: Path) -> None:
    """Write a dataset to ``path`` through a temporary file and a rename, so no reader sees half a file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)



def snapshot_dataset(snapshots: list, attrs: dict):
    """Field snapshots, NaN padded to the largest particle count: dims (snapshot, particle)."""
    import xarray as xr

    n = max(len(s["rho"]) for s in snapshots)
    shape = (len(snapshots), n)
    out = {k: np.full(shape, np.nan) for k in ("x", "y", "u", "v", "rho", "kind")}
    if any("level" in s for s in snapshots):
        out["level"] = np.full(shape, np.nan)
    for i, s in enumerate(snapshots):
        m = len(s["rho"])
        out["x"][i, :m], out["y"][i, :m] = s["pos"][:, 0], s["pos"][:, 1]
        out["u"][i, :m], out["v"][i, :m] = s["vel"][:, 0], s["vel"][:, 1]
        out["rho"][i, :m] = s["rho"]
        for key in ("kind", "level"):
            if key in s:
                out[key][i, :m] = s[key]
    meta = {"x": ("x position", "D"), "y": ("y position", "D"), "u": ("x velocity", "U"), "v": ("y velocity", "U"),
            "rho": ("density", "rho0"),
            "kind": ("particle kind (sphstudy.registry: 0 fluid, 2 inflow, 3 outflow)", "1"),
            "level": ("refinement level (0 the finest; its spacing doubles each level)", "1")}
    ds = xr.Dataset({k: (("snapshot", "particle"), v, {"long_name": meta[k][0], "units": meta[k][1]})
                     for k, v in out.items()},
                    coords={"t": ("snapshot", [float(s["t"]) for s in snapshots], {"long_name": "t* = t U / D"}),
                            "n_particles": ("snapshot", [len(s["rho"]) for s in snapshots])})
    ds.attrs = {**attrs, "complete": 1}
    return ds


def write_run(folder: Path, case, result, resumed_from: float | None = None) -> Path:
    """Write snapshots.nc (if any) and, last and atomically, run.nc; return run.nc's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ds = run_dataset(case, result, resumed_from=resumed_from)
    if result.snapshots:
        write_netcdf_atomic(snapshot_dataset(result.snapshots, {"config_hash": ds.attrs["config_hash"]}),
                            folder / SNAPSHOT_FILE)
    path = folder / RUN_FILE
    write_netcdf_atomic(ds, path)
    return path


def read_summary(path: Path) -> dict:
    """The scalar attributes of a run file (status, steady Cd, cost ...)."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return {k: nc.getncattr(k) for k in nc.ncattrs()}


def open_run(path: Path):
    import xarray as xr

    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()

