"""The run store: run folders named by the hash of the physics config, their config.yaml, and
whether a folder's run file is complete and of this code's physics version.

A run folder ``<output>/runs/<hash>/`` holds

``config.yaml``      the resolved physics config plus ``physics_version``, written when the run starts
``checkpoint.npz``   the run's state while it runs (:mod:`sphstudy.checkpoint`), removed at the end
``running.json``     the run's lock (:mod:`sphstudy.lock`): owner host, pid, heartbeat; removed at the end
``snapshots.nc``     field snapshots (``numerics.snapshot_times``), when any were asked for
``run.nc``           the result (:mod:`sphstudy.runfile`), written atomically
``cd.png``           Cd(t*): total, pressure and viscous parts

A complete run file is reused only when its ``physics_version`` equals :data:`PHYSICS_VERSION`
(:func:`is_current`); a run computed by solver code of another version is *stale*: the next job
moves its files aside (``run.stale-v<N>.nc`` ..., :func:`set_aside`) and computes it again in the
same folder.  The hash names the config only, so the folder of a stale run is found again.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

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
                     ("numerics", "fluid_start"): "lattice", ("numerics", "relax_sweeps"): 3000,
                     ("numerics", "relax_radius"): 1.0,
                     (None, "wall"): "paper", (None, "open_boundary"): "paper", (None, "density"): "paper",
                     (None, "integrator"): "paper", (None, "start"): "impulsive",
                     (None, "regularisation"): "none", ("numerics", "shift_correction"): "none",
                     ("numerics", "shift_wall"): "free", ("numerics", "shift_mean"): "kept",
                     ("numerics", "delta_coef"): 0.1,
                     ("numerics", "delta_form"): "molteni", ("numerics", "buffer_mass"): "fixed",
                     ("numerics", "kernel_correction"): "none", ("numerics", "tvf_pb"): 16.0,
                     ("numerics", "perturb_amplitude"): 0.0,
                     ("numerics", "perturb_start"): 2.0, ("numerics", "perturb_time"): 2.0,
                     ("numerics", "ramp_time"): 1.0, ("numerics", "outlet_sigma"): 0.25,
                     ("steady", "lift_growth"): 1.1, ("steady", "dp_probes"): False,
                     ("steady", "st_max"): 1.0, ("numerics", "precision"): "float64",
                     ("numerics", "start_from"): "",
                     (None, "scene"): "stream", (None, "probes"): [], ("refinement", "reinit_every"): 0}

#: the parameters of one scene that another scene does not read: left out of the hash of the other's runs
SCENE_ONLY = {"stream": ("domain", "side", "shift"), "channel": ("channel",)}

#: version of the solver's physics, written into every run file and config.yaml as
#: ``physics_version``.  Raise it with every change of the solver that changes the numbers a run
#: gives for the same config; run files of another version are then stale and are recomputed.  A run
#: file without the attribute is version 0.
PHYSICS_VERSION = 1


def physics_config(config: dict) -> dict:
    """The validated config without the keys that do not change the physics (``NON_PHYSICS``), without the
    options that hold their implicit value (``IMPLICIT_DEFAULTS``), and without the parameters of the scenes
    the run does not use (``SCENE_ONLY``)."""
    out = json.loads(json.dumps(config))
    scene = out.get("scene", "stream")
    for other, keys in SCENE_ONLY.items():
        if other != scene:
            for key in keys:
                out.pop(key, None)
    for section, key in NON_PHYSICS:
        if isinstance(out.get(section), dict):
            out[section].pop(key, None)
    if out.get("refinement", {}).get("levels", 1) == 1:
        out.pop("refinement", None)  # one spacing everywhere: the regions' sizes do not act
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
