"""A run that starts from another run's last fields (``numerics.start_from``): grid sequencing, as finite-volume
practice converges a fine mesh from a coarse one's solution.

The source is a finished run of the same flow (scene, Re and geometry) under the same output root, named by its
hash; its final snapshot (the fluid's and the buffers' positions, velocities and densities, ``snapshots.nc``)
is interpolated onto the new run's own particles, which keep the layout, spacing and levels of their case, and
the new run's clock starts at the source's last t*.  A fine run then spends its particle-steps after the
coarse one has carried the flow through the start and the wake's growth, and its record starts at the source's
end: its boundary layer, at the new spacing, re-forms within the first t* (docs/numerics.md measures it).

The interpolation is Shepard's (1968) normalised kernel average over the k nearest source particles, with a
Wendland C2 weight whose support is each point's k-th neighbour distance (the nearest-neighbour support of
adaptive SPH interpolation), so it follows the source's own variable spacing; a periodic axis takes the
source's images across it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import store
from .registry import FLUID, INFLOW, OUTFLOW

#: source particles each interpolated point averages over: 2-3 rings of a lattice
NEIGHBOURS = 16
#: the parameters that make two runs the same flow: a start from another flow is refused
SAME_FLOW = ("scene", "re", "domain", "side", "shift", "channel")


def check_source(config: dict, output, error) -> None:
    """Refuse ``numerics.start_from`` before any compute (``error(param, value, allowed)``): the source must be a
    finished run of this code's physics version under ``output``, of the same flow (``SAME_FLOW``), with a final
    snapshot, and end before this run's ``t_end``."""
    digest = config["numerics"].get("start_from", "")
    if not digest:
        return
    folder = store.run_dir(output, digest)
    run_file = folder / store.RUN_FILE
    if not store.is_current(run_file):
        raise error("numerics.start_from", digest, f"the hash of a finished run under {Path(output) / 'runs'} "
                    f"(no current {run_file})")
    source, _ = store.read_config(folder)
    for key in SAME_FLOW:
        if source.get(key) != config.get(key):
            raise error("numerics.start_from", digest, f"a run of the same flow: its {key} is {source.get(key)!r}, "
                        f"this run's {config.get(key)!r}")
    snapshot = folder / store.SNAPSHOT_FILE
    if not snapshot.exists():
        raise error("numerics.start_from", digest, f"a run that kept its final fields ({snapshot} is missing)")
    t_source = last_time(snapshot)
    if t_source >= config["t_end"]:
        raise error("numerics.start_from", digest, f"a run that ends before t_end={config['t_end']:g} (it ends at "
                    f"t* {t_source:g})")


def last_time(snapshot: Path) -> float:
    import xarray as xr

    with xr.open_dataset(snapshot) as ds:
        return float(ds["t"].values[-1])


def final_fields(snapshot: Path) -> dict:
    """The last snapshot's particles (NaN padding dropped): t*, pos, vel, rho, kind."""
    import xarray as xr

    with xr.open_dataset(snapshot) as ds:
        last = ds.isel(snapshot=-1)
        n = int(last["n_particles"].values)
        pos = np.stack([last["x"].values[:n], last["y"].values[:n]], axis=1)
        vel = np.stack([last["u"].values[:n], last["v"].values[:n]], axis=1)
        return {"t": float(last["t"].values), "pos": pos, "vel": vel, "rho": last["rho"].values[:n].astype(float),
                "kind": last["kind"].values[:n].astype(int)}


def with_periodic_images(pos: np.ndarray, values: np.ndarray, lo, length, periodic, reach: float):
    """The source points and their images across each periodic axis within ``reach`` of its ends."""
    for axis in range(2):
        if not periodic[axis]:
            continue
        near_lo = pos[:, axis] < lo[axis] + reach
        near_hi = pos[:, axis] > lo[axis] + length[axis] - reach
        shift = np.zeros(2)
        shift[axis] = length[axis]
        pos = np.concatenate([pos, pos[near_lo] + shift, pos[near_hi] - shift])
        values = np.concatenate([values, values[near_lo], values[near_hi]])
    return pos, values


def shepard_interpolate(src_pos: np.ndarray, src_values: np.ndarray, points: np.ndarray, k: int = NEIGHBOURS):
    """Shepard (1968) interpolation of ``src_values`` (rows per source point) at ``points``: a Wendland C2 weight
    (1 - q)^4 (1 + 4 q), q = r / R, with R each point's k-th nearest-neighbour distance (scipy's k-d tree: the
    search a well-kept library does best), normalised by the weights' sum."""
    from scipy.spatial import cKDTree

    k = min(k, len(src_pos))
    dist, index = cKDTree(src_pos).query(points, k=k)
    support = np.maximum(dist[:, -1:] * 1.0001, 1e-300)
    q = np.minimum(dist / support, 1.0)
    weight = (1.0 - q) ** 4 * (1.0 + 4.0 * q)
    weight /= weight.sum(axis=1, keepdims=True)
    return np.einsum("pk,pk...->p...", weight, src_values[index])


def warm_start(run, output) -> float:
    """Set ``run`` (a :class:`sphstudy.loop.Run` at t = 0) to the source run's last fields interpolated onto its
    particles, its clock to the source's last t*; returns that t*."""
    case = run.case
    fields = final_fields(store.run_dir(output, case.numerics["start_from"]) / store.SNAPSHOT_FILE)
    backend, p = run.backend, run.backend.particles
    n = p.n
    targets = np.isin(p.kind[:n], (FLUID, INFLOW, OUTFLOW))
    box = run.scene.box
    reach = 0.1 * max(box.length)  # far past the k nearest at any spacing a run of this box has
    src = np.concatenate([fields["vel"], fields["rho"][:, None]], axis=1)
    src_pos, src = with_periodic_images(fields["pos"], src, box.lo, box.length, box.periodic, reach)
    values = shepard_interpolate(src_pos, src, p.pos[:n][targets])
    p.vel[:n][targets] = values[:, :2]
    p.rho[:n][targets] = values[:, 2]
    backend.set_time(fields["t"] * case.diameter / case.velocity)
    backend.invalidate_rhs()
    # the samples keep the source's grid of t*, and the first is a step's, not the state before any force
    sample_dt = case.numerics["sample_every"] * case.diameter / case.velocity
    run.next_sample = np.floor(backend.time / sample_dt + 1e-9) * sample_dt
    run.sample_at_start = False
    return fields["t"]
