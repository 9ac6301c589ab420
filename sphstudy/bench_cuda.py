"""Benchmark of backend=cuda's step: ``python -m sphstudy.bench --backend cuda``.

The box of ``sphstudy.bench`` (a jittered periodic lattice, Morris viscosity, the background EOS, each scheme's
step), held by :class:`sphstudy.solver.cuda.backend.CudaBackend`.  Each row times ``--steps`` steps after two
warm-up steps (the first compiles every kernel), ending with a device synchronisation.

Columns:
  rate      particle-steps per second, best of ``--repeat`` timings (the median is in the JSON rows)
  transfer  share of the step's wall time spent copying between host and device: the scalars of dt (and,
            in a run, the force sums and the buffers' counts), timed around each copy
  dev MB    device memory of the run's arrays (particle rows, cell list, scratch), from their sizes
  compile   wall seconds of the first step (numba-cuda compiles each kernel on first launch; a new process
            compiles again, so this is the start-up cost of every run)
"""
from __future__ import annotations

import statistics
import time

DEFAULT_SIZES = (60000, 250000, 1000000, 4000000)
PRECISIONS = ("float64", "float32")


def device_bytes(backend) -> int:
    """Bytes of the device arrays a CudaBackend holds."""
    total = 0
    for holder in (backend, backend.d, backend.cells):
        for value in vars(holder).values():
            if hasattr(value, "nbytes") and hasattr(value, "copy_to_host"):
                total += int(value.nbytes)
    return total


def make_backend(make_solver, kernel: str, n_target: int, scheme: str, precision: str):
    """The benchmark box of ``make_solver`` (sphstudy.bench.make_solver), on the device."""
    from .solver.cuda.backend import CudaBackend
    from .solver.numba.core import Particles

    sol = make_solver(kernel, n_target, scheme=scheme)
    p = sol.p
    twin = Particles(pos=p.pos.copy(), vel=p.vel.copy(), rho=p.rho.copy(), mass=p.mass.copy(), kind=p.kind.copy())
    return CudaBackend(sol.settings, sol.box, twin, precision)


def time_cuda(make_solver, kernel: str, n_target: int, scheme: str, precision: str, steps: int, repeat: int) -> dict:
    """One row: rate, transfer share, device memory and first-step time of (kernel, N, scheme, precision)."""
    from numba import cuda

    backend = make_backend(make_solver, kernel, n_target, scheme, precision)
    t0 = time.perf_counter()
    backend.step()
    cuda.synchronize()
    first = time.perf_counter() - t0
    backend.step()
    cuda.synchronize()
    rates, shares = [], []
    for _ in range(repeat):
        backend.transfer_seconds = 0.0
        t0 = time.perf_counter()
        for _ in range(steps):
            backend.step()
        cuda.synchronize()
        wall = time.perf_counter() - t0
        rates.append(backend.n * steps / wall)
        shares.append(backend.transfer_seconds / wall)
    best = max(range(repeat), key=lambda i: rates[i])
    name = getattr(cuda.get_current_device(), "name", "numba's CUDA simulator")
    return {"backend": "cuda", "device": name.decode() if isinstance(name, bytes) else str(name), "kernel": kernel,
            "scheme": scheme, "precision": precision, "N": int(backend.n), "steps": steps, "rate": rates[best],
            "rate_median": statistics.median(rates), "transfer_share": shares[best],
            "device_mb": device_bytes(backend) / 2**20, "first_step_s": first}


def run(make_solver, kernels, sizes, schemes, precisions, steps: int, repeat: int, as_json: bool) -> int:
    """Print a row per kernel, size, scheme and precision; ``make_solver`` builds the box (sphstudy.bench)."""
    import json

    from .solver.cuda.backend import require_device

    require_device()
    head = (f"{'kernel':<9} {'scheme':<7} {'prec':<7} {'N':>8} {'rate [M/s]':>10} {'median':>7} {'transfer':>8} "
            f"{'dev MB':>7} {'compile [s]':>11}")
    if not as_json:
        print(head)
        print("-" * len(head))
    for kernel in kernels:
        for size in sizes:
            for scheme in schemes:
                for precision in precisions:
                    r = time_cuda(make_solver, kernel, size, scheme, precision, steps, repeat)
                    print(json.dumps(r) if as_json else
                          f"{r['kernel']:<9} {r['scheme']:<7} {r['precision']:<7} {r['N']:>8d} "
                          f"{r['rate'] / 1e6:>10.1f} {r['rate_median'] / 1e6:>7.1f} {100 * r['transfer_share']:>7.1f}% "
                          f"{r['device_mb']:>7.0f} {r['first_step_s']:>11.1f}", flush=True)
    return 0
