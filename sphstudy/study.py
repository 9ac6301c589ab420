"""The study dataset: every run file under a directory gathered into one xarray dataset
(:func:`collect`), written and read back (:func:`write_study`, :func:`open_study`), and reduced to
one pandas row per run (:func:`summary`)."""
from __future__ import annotations

import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import yaml

from .runfile import in_window, open_run, write_netcdf_atomic
from .steady import lift_spectrum_peak, spectral_shedding
from .store import CHECKPOINT_FILE, CONFIG_FILE, IMPLICIT_DEFAULTS, PHYSICS_VERSION, RUN_FILE, is_complete

STUDY_FILE = "study.nc"

#: t* width of the window over which summary() averages an unstable run's Cd before it failed
BEFORE_FAIL_WINDOW = 4.0
#: t* of the impulsive start's transient (Cd 2.6-2.8 and the density error's first peak of ~0.1 fall
#: in it); a before-failure window reaching into it says nothing about the flow, so it gets NaN
START_UP = 2.0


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
    write_netcdf_atomic(study, path)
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
        # the lift's spectral peak over the second half of the record: the St of a wake whose lift is too
        # irregular for the whole-period rule, where the peak is shedding (sphstudy.steady.spectral_shedding)
        spectrum = lift_spectrum_peak(t, r["cl"].values[:n], max(START_UP, 0.5 * t[-1])) if ok and n else {}
        row["strouhal_spectrum"] = spectrum["strouhal"] if spectral_shedding(spectrum) else math.nan
        row["strouhal_spectrum_share"] = spectrum.get("share", math.nan)
        row["strouhal_spectrum_resolution"] = spectrum.get("resolution", math.nan)
        row["strouhal_spectrum_p_noise"] = spectrum.get("p_noise", math.nan)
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
        config = yaml.safe_load(str(r["config_yaml"].values)) or {}
        numerics = config.get("numerics", {})
        row["refinement_levels"] = int((config.get("refinement") or {}).get("levels", 1))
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
