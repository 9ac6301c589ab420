"""Particle packing: the fluid's start relaxed against the boundaries before the run (``numerics.fluid_start=relaxed``).

A square lattice cut by a circle leaves the points next to the surface where the lattice happens to put
them: at one D/dx a point sits on the rear point of the surface, at the next the nearest is half a spacing
off, and in a recirculation bubble those particles stay for the whole run (docs/channel.md).  Packing moves
the FLUID particles, with the velocity field off, down the gradient of their concentration until the
arrangement is in balance with the fixed boundary particles, so that it depends on the geometry and not on
where the lattice fell (Colagrossi, Bouscasse, Antuono & Marrone 2012, Comput. Phys. Commun. 183; Negi &
Ramachandran 2021, Comput. Phys. Commun. 262; SPHinXsys's relaxation, Zhu, Zhang & Hu 2021).

Each sweep is one Fickian shift (sphstudy.solver.shifting, Sun et al. 2017) with a fixed coefficient

    delta r_a = -D sum_b [1 + R (W_ab / W(dx_a))^4] grad_a W_ab V_b,    D = strength h^2,

which is a gradient descent on the pair potential sum_ab (W_ab + R W_ab^5 / (5 W(dx)^4)) V_b, so the largest
shift decays and the sweeps stop when it falls below ``tolerance`` dx (or after ``max_sweeps``).  Only FLUID
particles move, and not those with an INFLOW or OUTFLOW particle in their support (the buffers keep their
lattice, which the inflow continues); BOUNDARY particles (the body, the channel walls) hold still.  Masses
stay m = rho0 dx^2, densities stay rho0: the particles' volumes stay the lattice's on average, and the run's
continuity equation starts from rest density.
"""
from __future__ import annotations

import numpy as np

from .cells import CELL_REACH, build_cells, cell_grid, gather_sorted
from .shifting import R_CLUMP, apply_shift, fickian_shift

FLUID, BOUNDARY = 0, 1


def relax_fluid(particles, box, kernel_code: int, h: float, support: float, rho0: float, dx: float,
                center, radius: float, strength: float = 0.1, tolerance: float = 1e-4,
                max_sweeps: int = 1000) -> tuple[int, float]:
    """Relax the FLUID particles of ``particles`` within ``radius`` of ``center`` (in place) against the
    fixed ones (module docstring): returns the sweeps taken and the largest shift of the last one, in dx."""
    n = particles.n
    kind = particles.kind
    saved = kind[:n].copy()
    offset = particles.pos[:n] - np.asarray(center, dtype=float)
    for d in range(2):
        if box.periodic[d]:  # the nearest image of the centre
            offset[:, d] -= box.length[d] * np.round(offset[:, d] / box.length[d])
    far = (saved == FLUID) & (np.hypot(offset[:, 0], offset[:, 1]) > radius)
    kind[:n][far] = BOUNDARY
    try:
        return _sweeps(particles, box, kernel_code, h, support, rho0, dx, strength, tolerance, max_sweeps)
    finally:
        kind[:n] = saved


def _sweeps(particles, box, kernel_code, h, support, rho0, dx, strength, tolerance, max_sweeps):
    n = particles.n
    lo = np.asarray(box.lo, dtype=float)
    length = np.asarray(box.length, dtype=float)
    periodic = np.asarray(box.periodic, dtype=np.bool_)
    ncell = cell_grid(length, periodic, support)
    cell_size = length / ncell
    shift = np.zeros_like(particles.pos)
    # zero speeds: the shift reads positions, volumes and kinds only
    still = np.zeros_like(particles.vel)
    rho = np.full(particles.rho.shape, rho0)
    largest, sweep = 0.0, 0
    while sweep < max_sweeps:
        sweep += 1
        order, cell_start, cell_sorted, _ = build_cells(particles.pos, particles.kind, n, lo, ncell, cell_size)
        fields, skind, _wall = gather_sorted(order, particles.pos, still, rho, particles.mass, particles.kind,
                                             particles.normal, particles.depth, 0, rho0, 1.0, 0.0)
        shift[:n] = 0.0
        fickian_shift(fields, skind, cell_start, cell_sorted, ncell, CELL_REACH, periodic, length, kernel_code, h,
                      support, order, strength * h * h, R_CLUMP, rho0, 0.1 * h, shift)
        apply_shift(particles.pos, particles.kind, n, shift, lo, length, periodic)
        largest = float(np.sqrt((shift[:n] ** 2).sum(axis=1).max())) / dx
        if largest < tolerance:
            break
    return sweep, largest
