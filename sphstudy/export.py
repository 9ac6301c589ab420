"""``python -m sphstudy.export RUN_DIR --vtk [--png]``: a run's field snapshots for ParaView, as one VTK
unstructured-grid file (.vtu, through meshio) per snapshot and a .pvd time series over them, with velocity,
pressure, density, vorticity, particle kind and refinement level; ``--png`` draws the vorticity of the last one.

Pressure is the gauge pressure P(rho) - P(rho0) over rho0 U^2 from the run's equation of state; vorticity
the SPH velocity gradient (sphstudy.solver.fields), in U / D."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import store

PVD_HEAD = '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
PVD_TAIL = "  </Collection>\n</VTKFile>\n"


def snapshot_fields(run_dir: Path) -> tuple[list[dict], object]:
    """The snapshots of a run folder as dicts of arrays (t, points, velocity, pressure, density, vorticity,
    kind), and the run's derived case."""
    import xarray as xr

    from .config import derive
    from .registry import EOS, KERNELS
    from .solver.fields import vorticity
    from .solver.physics import pressure

    config, _ = store.read_config(run_dir)
    case = derive(config)
    eos, kernel = EOS.code(case.eos), KERNELS.code(case.kernel)
    out = []
    with xr.open_dataset(Path(run_dir) / store.SNAPSHOT_FILE, engine="netcdf4") as ds:
        for i in range(ds.sizes["snapshot"]):
            m = int(ds["n_particles"].values[i])
            snap = ds.isel(snapshot=i)
            pos = np.c_[snap["x"].values[:m], snap["y"].values[:m]]
            vel = np.c_[snap["u"].values[:m], snap["v"].values[:m]]
            rho = snap["rho"].values[:m]
            kind = snap["kind"].values[:m] if "kind" in snap else np.zeros(m)
            level = snap["level"].values[:m] if "level" in snap else np.zeros(m)  # refinement's; 0 the finest
            p_ref = pressure(eos, case.rho0, case.rho0, case.cs, case.p0)
            p = np.array([pressure(eos, r, case.rho0, case.cs, case.p0) - p_ref for r in rho])
            # with refinement, at the finest level's h (the coarse particles' mass is 4^level that of a fine one)
            omega = vorticity(pos, vel, rho, case.particle_mass * 4.0 ** level, kernel, case.h, case.support)
            out.append({"t": float(snap["t"].values), "points": pos, "velocity": vel,
                        "pressure": p / (case.rho0 * case.velocity**2), "density": rho / case.rho0,
                        "vorticity": omega * case.diameter / case.velocity, "kind": kind.astype(np.int32),
                        "level": level.astype(np.int32)})
    return out, case


def write_vtk(run_dir: Path, out_dir: Path | None = None) -> Path:
    """snapshot_<k>.vtu per snapshot and snapshots.pvd (the time series) under ``out_dir`` (default
    RUN_DIR/vtk); returns the .pvd path."""
    import meshio

    run_dir = Path(run_dir)
    out_dir = Path(out_dir) if out_dir else run_dir / "vtk"
    out_dir.mkdir(parents=True, exist_ok=True)
    snapshots, _ = snapshot_fields(run_dir)
    entries = []
    for k, s in enumerate(snapshots):
        n = len(s["points"])
        points = np.c_[s["points"], np.zeros(n)]
        data = {"velocity": np.c_[s["velocity"], np.zeros(n)], "pressure": s["pressure"], "density": s["density"],
                "vorticity": s["vorticity"], "kind": s["kind"], "level": s["level"]}
        name = f"snapshot_{k:04d}.vtu"
        meshio.write(out_dir / name, meshio.Mesh(points, [("vertex", np.arange(n).reshape(-1, 1))], point_data=data))
        entries.append(f'    <DataSet timestep="{s["t"]:.6g}" group="" part="0" file="{name}"/>\n')
    pvd = out_dir / "snapshots.pvd"
    pvd.write_text(PVD_HEAD + "".join(entries) + PVD_TAIL)
    return pvd


def vorticity_figure(run_dir: Path, path: Path | None = None) -> Path:
    """The vorticity of the last snapshot, particles coloured by it (clipped at +-5 U / D)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    snapshots, case = snapshot_fields(run_dir)
    s = snapshots[-1]
    path = Path(path) if path else Path(run_dir) / "vorticity.png"
    width = case.length / case.diameter
    fig, ax = plt.subplots(figsize=(min(12.0, 2.0 + width * 0.6), 1.0 + 0.6 * case.width / case.diameter))
    sc = ax.scatter(s["points"][:, 0], s["points"][:, 1], c=s["vorticity"], s=1.0, cmap="RdBu_r", vmin=-5, vmax=5)
    fig.colorbar(sc, ax=ax, label="vorticity [U / D]")
    ax.set_aspect("equal")
    ax.set_title(f"t* = {s['t']:.1f}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def wake_length(points, velocity, rho, mass, case, reach: float = 4.0, samples: int = 801) -> float:
    """Length of the recirculation bubble behind the cylinder, from its rear surface, in D: the first point
    downstream where the Shepard-interpolated streamwise velocity on the wake's centre line turns from negative
    to positive (sphstudy.solver.probes.shepard_probe over the fluid particles), linearly interpolated between
    samples.  0 where the centre line has no reversed flow."""
    from .registry import EOS, KERNELS
    from .solver.probes import shepard_probe

    xc, yc = case.center
    xs = xc + case.diameter * np.linspace(0.5, 0.5 + reach, samples)
    kind = np.zeros(len(rho), dtype=np.int8)
    u = shepard_probe(np.c_[xs, np.full_like(xs, yc)], np.asarray(points, float), np.asarray(velocity, float),
                      np.asarray(rho, float), np.asarray(mass, float), kind, len(rho), KERNELS.code(case.kernel),
                      case.h, case.support, EOS.code(case.eos), case.rho0, case.cs, case.p0)[:, 1]
    if not np.nanmin(u) < 0.0:
        return 0.0
    turn = np.nonzero((u[:-1] < 0.0) & (u[1:] >= 0.0))[0]
    if not len(turn):
        return float(reach)
    k = turn[0]
    x0 = xs[k] + (xs[k + 1] - xs[k]) * (-u[k]) / (u[k + 1] - u[k])
    return float((x0 - xc) / case.diameter - 0.5)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sphstudy.export", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a run folder, results/runs/<hash>")
    ap.add_argument("--vtk", action="store_true", help="write RUN_DIR/vtk/snapshot_*.vtu and snapshots.pvd")
    ap.add_argument("--png", action="store_true", help="draw the vorticity of the last snapshot, RUN_DIR/vorticity.png")
    ap.add_argument("--wake", action="store_true", help="print the recirculation length behind the cylinder (in D) "
                    "at each snapshot")
    ap.add_argument("--out", type=Path, default=None, help="folder for the VTK files (default RUN_DIR/vtk)")
    args = ap.parse_args(argv)
    if not (args.run_dir / store.SNAPSHOT_FILE).is_file():
        print(f"sphstudy.export: error: {args.run_dir} has no {store.SNAPSHOT_FILE} (numerics.snapshot_times, "
              "numerics.final_snapshot)", file=sys.stderr)
        return 2
    if not (args.vtk or args.png or args.wake):
        print("sphstudy.export: error: nothing to do; give --vtk, --png and/or --wake", file=sys.stderr)
        return 2
    if args.wake:
        snapshots, case = snapshot_fields(args.run_dir)
        for s in snapshots:
            fluid = s["kind"] == 0
            length = wake_length(s["points"][fluid], s["velocity"][fluid], s["density"][fluid] * case.rho0,
                                 np.full(int(fluid.sum()), case.particle_mass), case)
            print(f"sphstudy.export: t* {s['t']:.2f}: recirculation length {length:.3f} D")
    if args.vtk:
        print(f"sphstudy.export: {write_vtk(args.run_dir, args.out)}")
    if args.png:
        print(f"sphstudy.export: {vorticity_figure(args.run_dir)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
