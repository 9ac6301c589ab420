"""The bench's whole-step rows (``python -m sphstudy.bench --scenes stream channel --levels 1 2``): run steps of
a cylinder case of each scene at D/dx 20, the force recorder and the boundary updates included, uniform or refined,
so that a refined row compares with the uniform one per particle-step; and the solver settings of each scheme the
bench times (``SCHEME_SETTINGS``).  Light to import: sphstudy.bench imports it before it measures the start-up."""
from __future__ import annotations

import itertools
import json
import math
import statistics
import sys
import time

#: the SolverSettings of each scheme's step in the box: modern is kick-drift-kick with delta-SPH and no
#: regularisation, modern_shift adds regularisation=shift, modern_shift_mean the shift less its kernel average (the
#: modern bundle), modern_one_search is modern with integrator=kdk_one_search (one neighbour search per step)
_MODERN = {"density": "delta", "integrator": "kdk", "c_visc": 0.125, "delta_form": "antuono"}
SCHEME_SETTINGS = {"paper": {}, "modern": _MODERN, "modern_shift": {**_MODERN, "regularisation": "shift"},
                   "modern_one_search": {**_MODERN, "integrator": "kdk_one_search"},
                   "modern_tvf": {**_MODERN, "regularisation": "tvf"},
                   "modern_shift_mean": {**_MODERN, "regularisation": "shift", "shift_mean": "removed"}}


def scene_case(scene: str, n_target: int, scheme: str, kernel: str, levels: int = 1, resolution: int = 20):
    """A cylinder case of about ``n_target`` particles in ``scene`` at D/dx ``resolution``: the stream's square side,
    or the channel's length at the benchmark's height 4.1 D, chosen for that count (its wall rows, 0.2 D on each side,
    counted in) as a multiple of 8 dx, so that four levels tile it; ``levels`` > 1 refines the far field (the count
    is the uniform one's)."""
    from .config import derive
    from .schemes import BUNDLES

    unit = 8.0 / resolution
    cfg = {"scene": scene, "kernel": kernel, "resolution": resolution, "re": 100.0}
    if scene == "stream":
        cfg["side"] = round(max(round((n_target ** 0.5) / resolution / unit), math.ceil(5.2 / unit)) * unit, 9)
    else:
        length = max(round(n_target / (4.5 * resolution**2) / unit), math.ceil(5.2 / unit)) * unit
        cfg["channel"] = {"length": round(length, 9), "height": 4.1}
    if scheme.startswith("modern"):
        cfg.update({k: v for k, v in BUNDLES["modern"].items() if k != "numerics"})
        cfg["numerics"] = dict(BUNDLES["modern"]["numerics"])
        cfg["integrator"] = SCHEME_SETTINGS[scheme]["integrator"]
        cfg["regularisation"] = SCHEME_SETTINGS[scheme].get("regularisation", "none")
        cfg["numerics"]["shift_mean"] = SCHEME_SETTINGS[scheme].get("shift_mean", "kept")
    return derive(cfg | ({"refinement": {"levels": levels}} if levels > 1 else {}))


def time_scenes(scene: str, n_target: int, scheme: str, kernel: str, steps: int, repeat: int, levels,
                threads: int | None = None, resolution: int = 20) -> list[dict]:
    """Particle-steps per second of whole run steps (the solver's step, the force recorder and the scene's
    boundary updates, ``sphstudy.loop.Run.advance``) of the case at each of ``levels``, from runs 50 steps past
    their start, timed in turns that alternate their order, so that a load on the machine slows every level alike;
    each row's ``cost_vs_uniform`` is the median over the turns of the uniform rate over its own (per particle-step).
    ``threads``: Numba threads for the timing (None: as they are).  Raises ConfigError where a level does not tile
    the scene."""
    import numba

    from .run import cylinder_run

    if threads is not None:
        numba.set_num_threads(threads)
    runs = {lev: cylinder_run(scene_case(scene, n_target, scheme, kernel, lev, resolution)) for lev in levels}
    for run in runs.values():
        for _ in range(50):
            run.advance()
    rates = {lev: [] for lev in levels}
    for turn in range(repeat):
        for lev in (levels if turn % 2 == 0 else levels[::-1]):
            run = runs[lev]
            before = run.particle_steps
            t0 = time.perf_counter()
            for _ in range(steps):
                run.advance()
            rates[lev].append((run.particle_steps - before) / (time.perf_counter() - t0))
    base = rates.get(1)
    return [{"scene": scene, "scheme": scheme, "kernel": kernel, "N": int(run.backend.n), "rate": max(rates[lev]),
             "rate_median": statistics.median(rates[lev]), "threads": run.backend.threads(), "levels": lev,
             "cost_vs_uniform": statistics.median(u / r for u, r in zip(base, rates[lev], strict=True)) if base else
             float("nan")} for lev, run in runs.items()]


def run_scenes(args, threads: list[int]) -> int:
    """Print a row per size, scheme, scene and refinement level of ``args`` (sphstudy.bench's options), the levels
    of one scene timed in alternating turns; a scene whose lattice does not tile a level is skipped with the
    reason; each timed on each of ``threads`` (sphstudy.bench.usable_threads)."""
    from .config import ConfigError

    levels = list(dict.fromkeys(args.levels))
    print(f"{'scene':<8} {'scheme':<17} {'kernel':<9} {'lev':>3} {'N':>8} {'thr':>3} {'rate [M/s]':>10} "
          f"{'median':>7} {'cost/uniform':>12}")
    for size, scheme, scene, nthreads in itertools.product(args.sizes, args.schemes, args.scenes, threads):
        try:
            rows = time_scenes(scene, size, scheme, args.kernels[0], args.steps, args.repeat, levels, nthreads,
                               args.resolution)
        except ConfigError as err:
            print(f"skipping {scene} with refinement.levels={levels}: {err}", file=sys.stderr)
            continue
        for r in rows:
            print(json.dumps(r) if args.json else
                  f"{r['scene']:<8} {r['scheme']:<17} {r['kernel']:<9} {r['levels']:>3d} {r['N']:>8d} "
                  f"{r['threads']:>3d} {r['rate'] / 1e6:>10.2f} {r['rate_median'] / 1e6:>7.2f} "
                  f"{r['cost_vs_uniform']:>12.2f}", flush=True)
    return 0
