"""Benchmark of the time step of each scheme: ``python -m sphstudy.bench``.

Times ``Solver.step()`` (sphstudy.solver.numba.core) in a periodic unit box: cell-list rebuild,
continuity (paper Eq. (1)), momentum (Eq. (2)) with pressure and the Morris et al. (1997)
viscosity (Eq. (6)), the ``background`` equation of state (Eq. (5)), time-step choice and the
update.  ``--schemes``: ``paper`` is modified Verlet (Monaghan 1994) with the summation filter
every 10 steps, as a cylinder run takes it; ``modern`` is kick-drift-kick with its continuity pass
and delta-SPH without the shift, ``modern_shift`` adds regularisation=shift (the delta+-SPH shift pass in the drift),
``modern_shift_mean`` the modern bundle's step, the shift less its kernel average (sphstudy.schemes; the wall and
open boundaries have nothing to act on in the box).
Particles start on a square lattice (spacing dx = 1 / n, N = n^2) jittered by 5% of dx, with
small random velocities (rms 0.01); h = 1.1 dx, Cs = 10,
nu = 0.01, P0 = 7.

Columns:
  scheme    paper or modern
  rate      particle-steps per second, best of ``--repeat`` timings of ``--steps`` steps
            (the median is in the JSON rows); after one untimed warm-up step
  neigh     share of the step time spent in the neighbour search: build_cells (counting sort
            into cells) plus gather_sorted (copy into cell order), timed inside the steps
  mem       bytes per particle at the peak of a step: the persistent arrays of Particles and
            Solver (their nbytes) plus the growth of the resident set during one step (peak
            VmHWM after resetting it through /proc/self/clear_refs, minus VmRSS before), measured
            in a fresh subprocess; Numba allocates its temporaries outside Python's allocator,
            so tracemalloc would not see them
  compile   first call in a fresh subprocess with an empty NUMBA_CACHE_DIR: import plus the
            first step of a small box, i.e. compiling every function of the step
  cached    the same in a second subprocess that finds the cache from the first
Compile and cached times do not depend on N or the thread count (one compiled step serves every
kernel); they are measured once per kernel.

``--precisions float64 float32`` times the numba step with the fields its pair walks read (gathered in cell order)
stored in each precision, the two solvers taking turns (the state and the arithmetic stay float64).

``--backend cuda`` times backend=cuda's step instead (sphstudy.bench_cuda: N = 60k to 4M, float64 and float32,
with the host-device transfer share).

``--passes`` times the pair passes of the two steps instead, on one cell list of the modern box: the paper's
full pass, the modern full pass, the modern density pass, each walked per particle (the gather) and each pair
once (the steps' walk), a bare density pass (the neighbour search and the kernel alone), and
integrator=kdk_one_search's two (the density pass keeping its neighbour lists, the full pass reading them), in ms
per call and against the paper's gather pass, interleaved so that load slows them alike.

``--scenes stream channel`` times whole run steps instead (``sphstudy.loop.Run.advance``: the solver step,
the force recorder and the scene's boundary updates) of a cylinder case of about each size in each scene,
D/dx 20 (``--resolution``), so the two scenes' costs per particle-step compare at the same N; ``--levels 1 2``
adds the case refined (sphstudy.regions) beside it, the levels timed in alternating turns, and its cost per
particle-step against the uniform one's (``cost/uniform``)."""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from .bench_scenes import SCHEME_SETTINGS

DEFAULT_KERNELS = ("quintic", "wendland")
DEFAULT_SIZES = (60000, 250000)
DEFAULT_THREADS = (1, 2)
DEFAULT_SCHEMES = ("paper", "modern", "modern_shift", "modern_shift_mean", "modern_one_search")
def make_solver(kernel: str, n_target: int, seed: int = 0, scheme: str = "paper", precision: str = "float64"):
    """Jittered periodic lattice of about ``n_target`` particles (n = round(sqrt(n_target))); ``precision``: the
    storage of the fields the pair walks read (SolverSettings.precision)."""
    import numpy as np

    from .solver.numba.core import Box, Particles, Solver, SolverSettings

    n1 = max(int(round(n_target ** 0.5)), 8)
    dx = 1.0 / n1
    xs = (np.arange(n1) + 0.5) * dx
    X, Y = np.meshgrid(xs, xs)
    pos = np.c_[X.ravel(), Y.ravel()]
    n = len(pos)
    rng = np.random.default_rng(seed)
    pos += rng.normal(0.0, 0.05 * dx, pos.shape)
    vel = rng.normal(0.0, 0.01, pos.shape)
    particles = Particles(pos=pos, vel=vel, rho=np.ones(n), mass=np.full(n, dx * dx), kind=np.zeros(n))
    settings = SolverSettings(kernel=kernel, viscosity="morris", eos="background", h=1.1 * dx, cs=10.0,
                              nu=0.01, p0=7.0, precision=precision, **SCHEME_SETTINGS[scheme])
    return Solver(settings, Box((0.0, 0.0), (1.0, 1.0), (True, True)), particles)


def persistent_bytes(sol) -> int:
    """Bytes of the arrays that live across steps (particle fields, Verlet history, right-hand side)."""
    import numpy as np

    total = 0
    for obj in (sol.p, sol):
        for value in vars(obj).values():
            if isinstance(value, np.ndarray):
                total += value.nbytes
    return total


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


class _Timed:
    """Wraps a function of sphstudy.solver.numba.core and adds its wall time to a counter."""

    def __init__(self, fn):
        self.fn = fn
        self.seconds = 0.0

    def __call__(self, *args):
        t0 = time.perf_counter()
        out = self.fn(*args)
        self.seconds += time.perf_counter() - t0
        return out


def time_kernel_size(kernel: str, n_target: int, threads: list[int], steps: int, repeat: int,
                     scheme: str = "paper", precisions: tuple = ("float64",)) -> list[dict]:
    """Rate and neighbour-search share for one (kernel, N, scheme) at each thread count and precision; the
    precisions' solvers take turns within every repeat, so that a loaded machine slows them alike."""
    import numba

    from .solver.numba import core

    gather, build = core.gather_sorted, core.build_cells
    gathered, cells = _Timed(gather), _Timed(build)
    solvers = {}
    try:
        core.build_cells, core.gather_sorted = cells, gathered
        for precision in precisions:
            solvers[precision] = make_solver(kernel, n_target, scheme=scheme, precision=precision)
            solvers[precision].step()  # warm-up: compile or load from cache, first-touch the arrays
        rows = []
        for nthreads in threads:
            numba.set_num_threads(nthreads)
            rates = {p: [] for p in precisions}
            share = {p: [] for p in precisions}
            for turn in range(repeat + 1):
                for precision in precisions:
                    sol = solvers[precision]
                    if turn == 0:
                        sol.step()  # at this thread count, untimed
                        continue
                    cells.seconds = gathered.seconds = 0.0
                    t0 = time.perf_counter()
                    for _ in range(steps):
                        sol.step()
                    wall = time.perf_counter() - t0
                    rates[precision].append(sol.p.n * steps / wall)
                    share[precision].append((cells.seconds + gathered.seconds) / wall)
            for precision in precisions:
                r = rates[precision]
                best = max(range(repeat), key=lambda i: r[i])
                rows.append(dict(kernel=kernel, scheme=scheme, precision=precision, N=solvers[precision].p.n,
                                 threads=nthreads, steps=steps, repeat=repeat, rate=r[best],
                                 rate_median=statistics.median(r), neigh_share=share[precision][best],
                                 threading_layer=numba.threading_layer()))
    finally:
        core.gather_sorted, core.build_cells = gather, build
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return rows


#: the pair passes ``--passes`` times on the modern box's state: (density_only, with delta-SPH, renormalised,
#: list_mode, each pair once); list_mode 1 keeps the neighbour lists and 2 reads them (integrator=kdk_one_search's
#: two passes, which take the gather walk); each pair once: sphstudy.solver.numba.pairs_once, the steps' walk
PASSES = {"full, paper (Eqs. 1-2), gather": (False, False, False, 0, False),
          "full, paper, each pair once": (False, False, False, 0, True),
          "full, modern (Eqs. 1-2 + delta-SPH), gather": (False, True, False, 0, False),
          "full, modern, each pair once": (False, True, False, 0, True),
          "density only, modern (renormalised delta-SPH), gather": (True, True, True, 0, False),
          "density only, modern, each pair once": (True, True, True, 0, True),
          "density only, bare (Eq. 1, neighbour search and kernel)": (True, False, False, 0, False),
          "density only, modern, keeping the lists": (True, True, True, 1, False),
          "full, reading the kept lists (Eqs. 1-2)": (False, False, False, 2, False)}


def time_passes(kernel: str, n_target: int, repeat: int, calls: int = 5) -> list[dict]:
    """Milliseconds per call of each pair pass of ``PASSES`` on one cell list of the modern box, the passes
    interleaved in every repeat so that a loaded machine slows them alike; best of ``repeat``."""
    import numpy as np

    from .solver.numba import core
    from .solver.numba.pairs_once import once_scratch, pairs_once

    sol = make_solver(kernel, n_target, scheme="modern")
    for _ in range(3):
        sol.step()
    s, p = sol.settings, sol.p
    order, cell_start, cell_sorted, _ = core.build_cells(p.pos, p.kind, p.n, sol._lo, sol._ncell, sol._cell_size)
    fields = core.gather_sorted(order, p.pos, p.vel, p.rho, p.mass, p.kind, p.normal, p.depth, sol.codes[2],
                                s.rho0, s.cs, s.p0)
    grad = sol.grad_rho[order]
    scratch = {name: np.zeros_like(getattr(sol, name)) for name in ("acc_p", "acc_v", "drho", "min_r2", "grad_rho")}
    lists = sol._neighbour_lists(order.shape[0])

    sh, sreach, reach = sol.sorted_h(order, cell_sorted)

    once = once_scratch(p.pos.shape[0])

    def call(density_only, delta, renormalise, list_mode, each_pair_once):
        if each_pair_once:
            pairs_once(*fields, cell_start, cell_sorted, sol._ncell, reach, sol._periodic, sol._len, sol.codes[0],
                       sol.codes[1], s.h, s.support, sh, sreach, s.mu, s.beta_max, sol.wall_code,
                       sol.delta_hc if delta else 0.0, density_only, grad if density_only else sol._no_grad,
                       scratch["grad_rho"], renormalise, order, scratch["acc_p"], scratch["acc_v"], scratch["drho"],
                       scratch["min_r2"], once)
            return
        core.pair_sums(*fields, cell_start, cell_sorted, sol._ncell, reach, sol._periodic, sol._len,
                       sol.codes[0], sol.codes[1], s.h, s.support, sh, sreach, s.mu, s.beta_max, sol.wall_code,
                       sol.delta_hc if delta else 0.0, density_only, grad if density_only else sol._no_grad,
                       scratch["grad_rho"], renormalise, order, scratch["acc_p"], scratch["acc_v"], scratch["drho"],
                       scratch["min_r2"], list_mode, *(lists if list_mode else sol._no_lists))

    best = {name: np.inf for name in PASSES}
    for flags in PASSES.values():  # in order: the list-keeping pass fills the lists the last one reads
        call(*flags)
    assert not lists[-1].any(), "the neighbour lists overflowed"
    for _ in range(repeat):
        for name, flags in PASSES.items():
            t0 = time.perf_counter()
            for _ in range(calls):
                call(*flags)
            best[name] = min(best[name], (time.perf_counter() - t0) / calls)
    ref = best[next(iter(PASSES))]
    return [dict(kernel=kernel, N=p.n, threads=numba_threads(), pass_=name, ms=1e3 * t, vs_paper_pass=t / ref)
            for name, t in best.items()]


def numba_threads() -> int:
    import numba

    return numba.get_num_threads()


# ----------------------------------------------------------------------------- subprocesses

def _child_start(kernel: str) -> dict:
    """Import plus first step of a small box (compiles or loads the cache)."""
    t0 = time.perf_counter()
    from .solver.numba import core  # noqa: F401  (the import is part of what is timed)

    t1 = time.perf_counter()
    sol = make_solver(kernel, 1600)
    t2 = time.perf_counter()
    sol.step()
    t3 = time.perf_counter()
    return dict(import_s=t1 - t0, setup_s=t2 - t1, first_step_s=t3 - t2, total_s=t3 - t0)


def _child_mem(kernel: str, n_target: int, scheme: str = "paper") -> dict:
    """Persistent bytes plus resident-set growth during one step, per particle."""
    import gc

    make_solver(kernel, 1600, scheme=scheme).step()  # load the compiled code before measuring
    sol = make_solver(kernel, n_target, scheme=scheme)
    n = sol.p.n
    gc.collect()
    rss0 = _status_kb("VmRSS")
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")  # reset the peak resident set size (VmHWM) to the current one
        method = "VmHWM after clear_refs"
    except OSError:
        method = "VmHWM since start (clear_refs not writable: an upper bound)"
    sol.step()
    peak = _status_kb("VmHWM")
    growth = max(peak - rss0, 0) * 1024
    persistent = persistent_bytes(sol)
    return dict(N=n, persistent_bytes=persistent, step_growth_bytes=growth,
                bytes_per_particle=(persistent + growth) / n, method=method)


def _run_child(args: list[str], env: dict) -> dict:
    cmd = [sys.executable, "-m", "sphstudy.bench", *args]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def startup_times(kernel: str) -> dict:
    """First-call compile time (fresh cache) and cached start-up time, each in a subprocess."""
    cache = tempfile.mkdtemp(prefix="sphstudy-bench-cache-")
    try:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = _run_child(["--_child", "start", "--kernels", kernel], env)
        warm = _run_child(["--_child", "start", "--kernels", kernel], env)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    return dict(compile_s=cold["total_s"], compile_first_step_s=cold["first_step_s"],
                cached_start_s=warm["total_s"], cached_first_step_s=warm["first_step_s"])


# ----------------------------------------------------------------------------- main

def _format(rows: list[dict]) -> str:
    head = f"{'kernel':<10} {'scheme':<21} {'N':>8} {'thr':>3} {'rate [M/s]':>10} {'median':>7} {'neigh':>6} " \
           f"{'mem [B/p]':>9} {'compile [s]':>11} {'cached [s]':>10}"
    lines = [head, "-" * len(head)]
    for r in rows:
        mem = r.get("bytes_per_particle")
        comp = r.get("compile_s")
        cached = r.get("cached_start_s")
        lines.append(
            f"{r['kernel']:<10} {r.get('scheme', 'paper') + ('/f32' if r.get('precision') == 'float32' else ''):<21} "
            f"{r['N']:>8d} {r['threads']:>3d} "
            f"{r['rate'] / 1e6:>10.2f} {r['rate_median'] / 1e6:>7.2f} "
            f"{100 * r['neigh_share']:>5.1f}% "
            f"{(f'{mem:.0f}' if mem is not None else '-'):>9} "
            f"{(f'{comp:.1f}' if comp is not None else '-'):>11} "
            f"{(f'{cached:.2f}' if cached is not None else '-'):>10}"
        )
    return "\n".join(lines)


def usable_threads(requested: list[int]) -> list[int]:
    """The thread counts of ``--threads`` that Numba can run (1 to NUMBA_NUM_THREADS), in order, once each; the
    others are named on stderr as skipped."""
    import numba

    available = numba.config.NUMBA_NUM_THREADS
    threads = [t for t in dict.fromkeys(requested) if 1 <= t <= available]
    for t in sorted(set(requested) - set(threads)):
        print(f"skipping threads={t}: Numba has {available} threads (NUMBA_NUM_THREADS)", file=sys.stderr)
    return threads


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sphstudy.bench", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--kernels", nargs="+", default=list(DEFAULT_KERNELS))
    ap.add_argument("--sizes", nargs="+", type=int, default=None,
                    help=f"target particle counts (default {' '.join(map(str, DEFAULT_SIZES))}; with --backend cuda "
                         "60000 250000 1000000 4000000)")
    ap.add_argument("--threads", nargs="+", type=int, default=list(DEFAULT_THREADS))
    ap.add_argument("--schemes", nargs="+", choices=list(SCHEME_SETTINGS), default=list(DEFAULT_SCHEMES))
    ap.add_argument("--steps", type=int, default=10, help="steps per timing")
    ap.add_argument("--repeat", type=int, default=3, help="timings per row (best is reported)")
    ap.add_argument("--json", action="store_true", help="print one JSON object per row instead of a table")
    ap.add_argument("--no-startup", action="store_true", help="skip the compile / cached start-up subprocesses")
    ap.add_argument("--no-memory", action="store_true", help="skip the memory subprocesses")
    ap.add_argument("--scenes", nargs="+", choices=("stream", "channel"), default=None,
                    help="time whole run steps of these scenes (solver step, force, boundary updates) at about "
                         "each --sizes count instead of the solver step in the periodic box")
    ap.add_argument("--levels", nargs="+", type=int, default=[1], help="with --scenes: refinement.levels")
    ap.add_argument("--resolution", type=int, default=20,
                    help="with --scenes: D/dx at the body of the cases")
    ap.add_argument("--backend", choices=("numba", "cuda"), default="numba",
                    help="cuda: time backend=cuda's step on the GPU (sphstudy.bench_cuda; default sizes 60k-4M)")
    ap.add_argument("--precisions", nargs="+", choices=("float64", "float32"), default=None,
                    help="the storage of the device arrays (--backend cuda; default both), or of the fields the "
                         "pair walks read, gathered in cell order (numba; default float64)")
    ap.add_argument("--passes", action="store_true",
                    help="time each pair pass of the two schemes' steps (full and density-only) on one cell list, "
                         "in ms per call and against the paper's full pass")
    ap.add_argument("--against", metavar="REV", help="time commit REV's step and this tree's in alternating turns "
                    "and print the ratio per row (sphstudy.bench_against)")
    ap.add_argument("--rounds", type=int, default=4, help="with --against: turns of each tree")
    ap.add_argument("--_child", choices=("start", "mem"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.against:
        from .bench_against import compare, own_options_dropped

        return compare(args.against, own_options_dropped(sys.argv[1:] if argv is None else argv), args.rounds)
    if args.backend == "cuda":
        from . import bench_cuda
        from .registry import CUDA_REFUSES

        refused = [s for s in args.schemes if any(SCHEME_SETTINGS[s].get(k) in v for k, v in CUDA_REFUSES.items())]
        if refused:
            print(f"backend=cuda does not run {', '.join(refused)} (sphstudy.registry.CUDA_REFUSES); timing the rest",
                  file=sys.stderr)
        schemes = [s for s in args.schemes if s not in refused]
        return bench_cuda.run(make_solver, args.kernels, args.sizes or list(bench_cuda.DEFAULT_SIZES), schemes,
                              args.precisions or ["float64", "float32"], args.steps, args.repeat, args.json)
    args.sizes = args.sizes or list(DEFAULT_SIZES)
    if args.scenes:
        from .bench_scenes import run_scenes

        return run_scenes(args, usable_threads(args.threads))

    if args.passes:
        print(f"{'kernel':<10} {'N':>8} {'thr':>3} {'pass':<56} {'ms':>7} {'vs paper pass':>13}")
        for kernel in args.kernels:
            for size in args.sizes:
                for r in time_passes(kernel, size, args.repeat):
                    print(json.dumps(r) if args.json else f"{r['kernel']:<10} {r['N']:>8d} {r['threads']:>3d} "
                          f"{r['pass_']:<56} {r['ms']:>7.1f} {r['vs_paper_pass']:>13.2f}", flush=True)
        return 0
    if args._child == "start":
        print(json.dumps(_child_start(args.kernels[0])))
        return 0
    if args._child == "mem":
        print(json.dumps(_child_mem(args.kernels[0], args.sizes[0], args.schemes[0])))
        return 0


    from .registry import KERNELS

    for k in args.kernels:
        KERNELS.code(k)
    threads = usable_threads(args.threads)

    rows = []
    for kernel in args.kernels:
        startup = {} if args.no_startup else startup_times(kernel)
        for size in args.sizes:
            for scheme in args.schemes:
                mem = {} if args.no_memory else _run_child(
                    ["--_child", "mem", "--kernels", kernel, "--sizes", str(size), "--schemes", scheme],
                    dict(os.environ))
                for row in time_kernel_size(kernel, size, threads, args.steps, args.repeat, scheme,
                                            tuple(args.precisions or ["float64"])):
                    row.update(startup)
                    if mem:
                        row.update(bytes_per_particle=mem["bytes_per_particle"],
                                   persistent_bytes=mem["persistent_bytes"],
                                   step_growth_bytes=mem["step_growth_bytes"], memory_method=mem["method"])
                    rows.append(row)
                    if args.json:
                        print(json.dumps(row), flush=True)
    if not args.json:
        print(_format(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
