"""Run folders, run files and study datasets.

A run folder ``<output>/runs/<hash>/`` is named by :func:`config_hash` of the resolved physics
config.  It holds

``config.yaml``      the resolved physics config plus ``physics_version``, written when the run starts
``checkpoint.npz``   the run's state while it runs (``run_case(checkpoint=...)``), removed at the end
``running.json``     the run's lock (:mod:`sphstudy.lock`): owner host, pid, heartbeat; removed at the end
``snapshots.nc``     field snapshots (``numerics.snapshot_times``), when any were asked for
``run.nc``           the result: time series along ``sample`` (coordinate ``t`` = t*), swept
                     parameters as scalar coordinates, flat attributes (config, derived values,
                     status, steady answer, cost, versions, ``physics_version``, ``complete = 1``);
                     written atomically
``cd.png``           Cd(t*): total, pressure and viscous parts

A complete run file is reused only when its ``physics_version`` equals :data:`PHYSICS_VERSION`
(:func:`is_current`); a run computed by solver code of another version is *stale*: the next job
moves its files aside (``run.stale-v<N>.nc`` ..., :func:`set_aside`) and computes it again in the
same folder.  The hash names the config only, so the folder of a stale run is found again.

:func:`collect` gathers every ``run.nc`` under a directory into one study dataset (``run`` x
``sample``); :func:`open_study` reads it back and :func:`summary` reduces it to a DataFrame.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import socket
import subprocess
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import yaml

RUN_FILE = "run.nc"
SNAPSHOT_FILE = "snapshots.nc"
CHECKPOINT_FILE = "checkpoint.npz"
CONFIG_FILE = "config.yaml"
LOCK_FILE = "running.json"
FIGURE_FILE = "cd.png"
STUDY_FILE = "study.nc"

#: config keys that do not change the physics of a run: left out of its hash
NON_PHYSICS = {("numerics", "checkpoint_every_s")}

#: options whose value here is left out of the hash: a config holding this value hashes as one
#: without the key.  Each value is the one that reproduces run files written without the option,
#: so those files keep their folder; it need not be the option's default (``config.Numerics``).
#: A section of None is a top-level key
IMPLICIT_DEFAULTS = {("numerics", "body_density"): "continuity", ("numerics", "outflow_density"): "frozen",
                     ("numerics", "shifting"): "none", ("numerics", "shift_coef"): 16.0,
                     ("numerics", "surface_clearance"): 0.0, ("numerics", "force_sampling"): "instant",
                     (None, "wall"): "paper", (None, "open_boundary"): "paper", (None, "density"): "paper",
                     (None, "integrator"): "paper", (None, "start"): "impulsive", ("numerics", "delta_coef"): 0.1,
                     ("numerics", "delta_form"): "molteni",
                     ("numerics", "ramp_time"): 1.0, ("numerics", "outlet_sigma"): 0.25,
                     ("steady", "lift_growth"): 1.1}

#: version of the solver's physics, written into every run file and config.yaml as
#: ``physics_version``.  Raise it with every change of the solver that changes the numbers a run
#: gives for the same config; run files of another version are then stale and are recomputed.  A run
#: file without the attribute is version 0.
PHYSICS_VERSION = 1

#: units of the run.SERIES variables (nondimensional: D = U = rho0 = 1); '1' where dimensionless
UNITS = {
    "t": "1", "cd": "1", "cd_pressure": "1", "cd_viscous": "1", "cl": "1", "cl_pressure": "1", "cl_viscous": "1",
    "cd_pressure_uniform": "1",
    "max_density_error": "1", "kinetic_energy": "rho0 U^2 D^2", "n_fluid": "1", "dt": "D/U", "penetration": "dx",
    "min_pair_ratio": "1", "mass_flux_in": "rho0 U D", "mass_flux_out": "rho0 U D",
}

#: t* width of the window over which summary() averages an unstable run's Cd before it failed
BEFORE_FAIL_WINDOW = 4.0
#: t* of the impulsive start's transient (Cd 2.6-2.8 and the density error's first peak of ~0.1 fall
#: in it); a before-failure window reaching into it says nothing about the flow, so it gets NaN
START_UP = 2.0

#: per-run scalar attributes that summary() and collect() read
STEADY_KEYS = ("cd", "cd_uncertainty", "strouhal", "cl_amplitude")


# -- hashing and folders ------------------------------------------------------------------------------
def physics_config(config: dict) -> dict:
    """The validated config without the keys that do not change the physics (``NON_PHYSICS``) and
    without the options that hold their implicit value (``IMPLICIT_DEFAULTS``)."""
    out = json.loads(json.dumps(config))
    for section, key in NON_PHYSICS:
        if isinstance(out.get(section), dict):
            out[section].pop(key, None)
    for (section, key), implicit in IMPLICIT_DEFAULTS.items():
        where = out if section is None else out.get(section)
        if isinstance(where, dict) and where.get(key, implicit) == implicit:
            where.pop(key, None)
    return out


def _canonical(value):
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | float):
        return float(value)  # 1 and 1.0 are the same parameter value
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    return str(value)


def config_hash(config: dict, length: int = 12) -> str:
    """sha256 of the canonical JSON of the validated physics config (``validate(cfg)``), ``length`` hex."""
    text = json.dumps(_canonical(physics_config(config)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def run_dir(output, digest: str) -> Path:
    return Path(output) / "runs" / digest


def write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def config_yaml(config: dict) -> str:
    return yaml.safe_dump(json.loads(json.dumps(config)), sort_keys=False)


def write_config(folder: Path, config: dict) -> None:
    """config.yaml: the physics config, then ``physics_version`` (the code's PHYSICS_VERSION)."""
    text = config_yaml(config) + yaml.safe_dump({"physics_version": PHYSICS_VERSION})
    write_text_atomic(Path(folder) / CONFIG_FILE, text)


def read_config(folder: Path) -> tuple[dict, int]:
    """(physics config, physics version) from a run folder's config.yaml (version 0 without the key)."""
    data = yaml.safe_load((Path(folder) / CONFIG_FILE).read_text()) or {}
    version = int(data.pop("physics_version", 0))
    return data, version


def checkpoint_time(path: Path) -> float | None:
    """t* of the last sample stored in a checkpoint, or None when there is none (or it is unreadable)."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path) as d:
            t = d["series_t"]
            return float(t[-1]) if len(t) else 0.0
    except Exception:  # noqa: BLE001 - a torn checkpoint: start again
        path.unlink(missing_ok=True)
        return None


# -- provenance ---------------------------------------------------------------------------------------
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
    from .run import SERIES

    series = result.series
    n = len(series["t"])
    data_vars = {}
    for name, values in series.items():
        if name == "t":
            continue
        data_vars[name] = ("sample", np.asarray(values, dtype=float),
                           {"long_name": SERIES.get(name, name), "units": UNITS.get(name, "1")})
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
    attrs.update({f"derived_{k}": _attr(v) for k, v in case.derived().items()})
    attrs.update({f"scene_{k}": _attr(v) for k, v in (result.scene or {}).items()})
    attrs.update(provenance())
    attrs["complete"] = 1
    ds.attrs = {k: _attr(v) for k, v in attrs.items()}
    return ds


def _to_netcdf_atomic(ds, path: Path) -> None:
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
    out = {k: np.full(shape, np.nan) for k in ("x", "y", "u", "v", "rho")}
    for i, s in enumerate(snapshots):
        m = len(s["rho"])
        out["x"][i, :m], out["y"][i, :m] = s["pos"][:, 0], s["pos"][:, 1]
        out["u"][i, :m], out["v"][i, :m] = s["vel"][:, 0], s["vel"][:, 1]
        out["rho"][i, :m] = s["rho"]
    meta = {"x": ("x position", "D"), "y": ("y position", "D"), "u": ("x velocity", "U"), "v": ("y velocity", "U"),
            "rho": ("density", "rho0")}
    ds = xr.Dataset({k: (("snapshot", "particle"), v, {"long_name": meta[k][0], "units": meta[k][1]})
                     for k, v in out.items()},
                    coords={"t": ("snapshot", [float(s["t"]) for s in snapshots], {"long_name": "t* = t U / D"}),
                            "n_particles": ("snapshot", [len(s["rho"]) for s in snapshots])})
    ds.attrs = {**attrs, "complete": 1}
    return ds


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


def write_run(folder: Path, case, result, resumed_from: float | None = None) -> Path:
    """Write snapshots.nc (if any), cd.png and, last and atomically, run.nc; return run.nc's path."""
    from .config import SWEPT

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ds = run_dataset(case, result, resumed_from=resumed_from)
    if result.snapshots:
        _to_netcdf_atomic(snapshot_dataset(result.snapshots, {"config_hash": ds.attrs["config_hash"]}),
                          folder / SNAPSHOT_FILE)
    title = " ".join(f"{k}={case.config[k]}" for k in SWEPT) + f"\n{result.status}: {result.reason}"
    try:
        plot_cd(folder / FIGURE_FILE, result.series, title,
                (ds.attrs["window_start"], ds.attrs["window_end"]), ds.attrs["steady_cd"])
    except Exception as exc:  # noqa: BLE001 - a figure is not worth losing a run over
        print(f"sphstudy: warning: no figure for {folder}: {exc}")
    path = folder / RUN_FILE
    _to_netcdf_atomic(ds, path)
    return path


def is_complete(path: Path) -> bool:
    """True when ``path`` is a readable run file with ``complete = 1`` (a truncated file is not)."""
    path = Path(path)
    if not path.is_file():
        return False
    try:
        import netCDF4

        with netCDF4.Dataset(path) as nc:
            if int(getattr(nc, "complete", 0)) != 1:
                return False
            nc.variables["cd"][:]  # the data are readable too
        return True
    except Exception:  # noqa: BLE001 - any failure to read means: not complete
        return False


def physics_version(path: Path) -> int:
    """The ``physics_version`` of a run file; 0 for a file written without it."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return int(getattr(nc, "physics_version", 0))


def is_current(path: Path) -> bool:
    """True when ``path`` is complete (:func:`is_complete`) and of this code's PHYSICS_VERSION."""
    return is_complete(path) and physics_version(path) == PHYSICS_VERSION


def set_aside(folder: Path, version: int, names=(RUN_FILE, SNAPSHOT_FILE, FIGURE_FILE)) -> list[Path]:
    """Move a stale run's files (default: run.nc, snapshots.nc, cd.png) out of the way, to
    ``run.stale-v<version>.nc`` etc. (``.2``, ``.3`` ... before the suffix if taken); return the new
    paths.  Nothing is deleted."""
    folder = Path(folder)
    moved = []
    for name in names:
        src = folder / name
        if not src.exists():
            continue
        stem, suffix = src.stem, src.suffix
        k = 1
        while True:
            dst = folder / f"{stem}.stale-v{version}{'' if k == 1 else f'.{k}'}{suffix}"
            if not dst.exists():
                break
            k += 1
        os.replace(src, dst)
        moved.append(dst)
    return moved


def read_summary(path: Path) -> dict:
    """The scalar attributes of a run file (status, steady Cd, cost ...)."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return {k: nc.getncattr(k) for k in nc.ncattrs()}


def open_run(path: Path):
    import xarray as xr

    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()


# -- the study dataset ------------------------------------------------------------------------------------
def find_runs(root: Path) -> dict:
    """Run folders under ``root``: {'complete': [run.nc ...], 'corrupt': [...], 'incomplete': [folder ...]}.

    'complete' includes stale run files (another PHYSICS_VERSION); :func:`collect` flags them."""
    root = Path(root)
    found = {"complete": [], "corrupt": [], "incomplete": []}
    folders = {p.parent for name in (RUN_FILE, CONFIG_FILE, CHECKPOINT_FILE) for p in root.rglob(name)}
    for folder in sorted(folders):
        run_file = folder / RUN_FILE
        if is_complete(run_file):
            found["complete"].append(run_file)
        elif run_file.exists():
            found["corrupt"].append(run_file)
        else:
            found["incomplete"].append(folder)
    return found


def collect(root: Path):
    """Every complete run.nc under ``root`` as one dataset (run x sample) and the report of the others.

    Returns ``(dataset, report)``; ``report`` has lists 'complete', 'corrupt', 'incomplete', 'unstable'
    and 'stale' (complete run files of another PHYSICS_VERSION: still in the dataset, flagged).
    Parameters (config.SWEPT) are coordinates along ``run`` (the run hash); per-run scalars (status,
    steady Cd, cost, derived values ...) are variables along ``run``, among them ``physics_version``
    (0 for files written without it) and ``stale`` (1 where it differs from PHYSICS_VERSION); series
    are NaN padded.
    """
    import xarray as xr

    from .config import SWEPT

    found = find_runs(root)
    runs = []
    for path in found["complete"]:
        try:
            runs.append((path, open_run(path)))
        except Exception:  # noqa: BLE001 - became unreadable in between
            found["corrupt"].append(path)
    found["complete"] = [p for p, _ in runs]
    found["unstable"] = [p for p, ds in runs if ds.attrs.get("status") != "ok"]
    versions = [int(ds.attrs.get("physics_version", 0)) for _, ds in runs]
    found["stale"] = [p for (p, _), v in zip(runs, versions, strict=True) if v != PHYSICS_VERSION]
    if not runs:
        return None, found
    n_sample = max(ds.sizes["sample"] for _, ds in runs)
    names = [ds.attrs.get("config_hash", p.parent.name) for p, ds in runs]
    series_names = list(dict.fromkeys(k for _, ds in runs for k in ds.data_vars))
    data = {}
    for key in series_names:
        arr = np.full((len(runs), n_sample), np.nan)
        attrs = {}
        for i, (_, ds) in enumerate(runs):
            if key in ds:
                arr[i, : ds.sizes["sample"]] = ds[key].values
                attrs = attrs or dict(ds[key].attrs)
        data[key] = (("run", "sample"), arr, attrs)
    t = np.full((len(runs), n_sample), np.nan)
    for i, (_, ds) in enumerate(runs):
        t[i, : ds.sizes["sample"]] = ds["t"].values
    coords = {"run": names, "sample": np.arange(n_sample),
              "t": (("run", "sample"), t, {"long_name": "t* = t U / D", "units": "1"})}
    for key in SWEPT:
        values = [ds[key].values.item() if key in ds.coords else IMPLICIT_DEFAULTS.get((None, key)) for _, ds in runs]
        if all(isinstance(v, str) for v in values):
            coords[key] = ("run", np.array(values, dtype=object))
        elif all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in values):
            coords[key] = ("run", np.array(values, dtype=np.int64))
        else:
            coords[key] = ("run", np.array([np.nan if v is None else v for v in values], dtype=float))
    attr_names = list(dict.fromkeys(k for _, ds in runs for k in ds.attrs if k not in ("complete", "title")))
    for key in attr_names:
        values = [ds.attrs.get(key) for _, ds in runs]
        if all(isinstance(v, str) for v in values if v is not None):
            data[key] = ("run", np.array(["" if v is None else v for v in values], dtype=object))
        else:
            data[key] = ("run", np.array([np.nan if not isinstance(v, int | float | np.number) else v
                                          for v in values], dtype=float))
    data["physics_version"] = ("run", np.array(versions, dtype=np.int64))
    data["stale"] = ("run", np.array([int(v != PHYSICS_VERSION) for v in versions], dtype=np.int64),
                     {"long_name": f"1: computed with another physics version than {PHYSICS_VERSION}"})
    data["n_samples"] = ("run", np.array([ds.sizes["sample"] for _, ds in runs]))
    data["run_file"] = ("run", np.array([str(p) for p, _ in runs], dtype=object))
    study = xr.Dataset(data, coords=coords)
    study.attrs = {"title": "sphstudy study dataset", "root": str(Path(root).resolve()), "n_runs": len(runs),
                   "created": datetime.now(UTC).isoformat(timespec="seconds")}
    return study, found


def write_study(study, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _to_netcdf_atomic(study, path)
    return path


def open_study(path):
    """The study dataset written by ``python -m sphstudy.collect`` (loaded into memory)."""
    import xarray as xr

    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()


def summary(ds):
    """One row per run: every parameter, steady Cd (+ uncertainty), its pressure and viscous parts,
    Cl amplitude, Strouhal number, status, reason, t_stop, wall_s, particle_steps, the options of
    IMPLICIT_DEFAULTS, ``physics_version`` and ``stale`` (True where it is not PHYSICS_VERSION).

    The means are over the run's steady window (the last ``steady.window`` of t* when the steady
    rule did not hold); Cd and its parts are NaN for unstable runs, Strouhal NaN without shedding.
    For unstable runs ``cd_before_fail`` / ``cd_viscous_before_fail`` hold the means over
    BEFORE_FAIL_WINDOW t* ending 1 t* before the failure (NaN for finished runs, and when that window
    would reach back into the first START_UP t* of the impulsive start).
    """
    import pandas as pd

    from .config import SWEPT

    rows = []
    for i in range(ds.sizes["run"]):
        r = ds.isel(run=i)
        row = {"run": str(r["run"].values)}
        for key in SWEPT:
            v = r[key].values.item() if key in r.coords else IMPLICIT_DEFAULTS.get((None, key))
            row[key] = str(v) if isinstance(v, str | bytes) else v
        ok = str(r["status"].values) == "ok"
        n = int(r["n_samples"].values)
        t = r["t"].values[:n]
        sel = in_window(t, float(r["window_start"].values), float(r["window_end"].values), str(r["window_kind"].values))
        means = {k: float(np.mean(r[k].values[:n][sel])) if ok and sel.any() else math.nan
                 for k in ("cd", "cd_pressure", "cd_viscous")}
        steady_cd = float(r["steady_cd"].values)
        row["cd"] = steady_cd if ok and math.isfinite(steady_cd) else means["cd"]
        row["cd_uncertainty"] = float(r["steady_cd_uncertainty"].values) if ok else math.nan
        row["cd_pressure"], row["cd_viscous"] = means["cd_pressure"], means["cd_viscous"]
        amp = float(r["steady_cl_amplitude"].values)
        if not math.isfinite(amp) and ok and sel.any():
            cl = r["cl"].values[:n][sel]
            amp = float(0.5 * (cl.max() - cl.min()))
        row["cl_amplitude"] = amp
        row["strouhal"] = float(r["steady_strouhal"].values)
        # an unstable run is data too: its Cd over one window ending 1 t* before the failure (the
        # last t* is left out, where the instability already shows in the force)
        w = BEFORE_FAIL_WINDOW
        t_fail = float(r["t_fail"].values)
        after_start = math.isfinite(t_fail) and t_fail - 1.0 - w >= START_UP
        before = (t > t_fail - 1.0 - w) & (t <= t_fail - 1.0) if not ok and after_start else t < -1
        for key in ("cd", "cd_viscous"):
            row[f"{key}_before_fail"] = float(np.mean(r[key].values[:n][before])) if before.any() else math.nan
        for key in ("status", "reason", "stop_rule"):
            row[key] = str(r[key].values)
        numerics = (yaml.safe_load(str(r["config_yaml"].values)) or {}).get("numerics", {})
        for (section, key), implicit in IMPLICIT_DEFAULTS.items():
            if section == "numerics":  # a file written without the option ran with its implicit value
                row[key] = numerics.get(key, implicit)
        version = int(r["physics_version"].values) if "physics_version" in r else 0
        row["physics_version"] = version
        row["stale"] = version != PHYSICS_VERSION
        for key in ("t_stop", "t_fail", "wall_s"):
            row[key] = float(r[key].values)
        row["particle_steps"] = int(r["particle_steps"].values)
        rows.append(row)
    df = pd.DataFrame(rows)
    for key in SWEPT:
        if key in df and df[key].dtype == object:
            df[key] = df[key].astype(str)
    return df
