"""Time integration: modified Verlet (Monaghan 1994), kick-drift-kick, and the time-step criteria, paper
Eqs. (14)-(16)."""
from __future__ import annotations

import numba as nb
import numpy as np

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4

CRITERIA = ("cfl", "viscous", "force")


@nb.njit(cache=True, parallel=True)
def verlet_update(pos, vel, rho, vel_prev, rho_prev, acc, drho, kind, n, dt, euler,
                  lo, box_len, periodic):
    """One modified-Verlet step (Monaghan 1994) in place.

    Verlet:  v^{n+1} = v^{n-1} + 2 dt a^n,  rho^{n+1} = rho^{n-1} + 2 dt D^n,
             x^{n+1} = x^n + dt v^n + dt^2 a^n / 2.
    Every few steps (``euler`` true) the leapfrog pair is re-coupled by an Euler step:
             v^{n+1} = v^n + dt a^n,  rho^{n+1} = rho^n + dt D^n.
    FLUID particles take the full update; BOUNDARY particles keep their (wall) velocity and move
    with it, with density from Eq. (1); INFLOW and OUTFLOW particles move with their frozen
    velocity and keep their density.  Positions wrap along periodic axes.
    """
    for i in nb.prange(n):
        k = kind[i]
        if k == DEAD:
            continue
        if k == FLUID:
            for d in range(2):
                v = vel[i, d]
                pos[i, d] += dt * v + 0.5 * dt * dt * acc[i, d]
                if euler:
                    vel[i, d] = v + dt * acc[i, d]
                else:
                    vel[i, d] = vel_prev[i, d] + 2.0 * dt * acc[i, d]
                vel_prev[i, d] = v
        else:
            for d in range(2):
                pos[i, d] += dt * vel[i, d]
                vel_prev[i, d] = vel[i, d]
        if k == FLUID or k == BOUNDARY:
            r = rho[i]
            if euler:
                rho[i] = r + dt * drho[i]
            else:
                rho[i] = rho_prev[i] + 2.0 * dt * drho[i]
            rho_prev[i] = r
        else:
            rho_prev[i] = rho[i]
        for d in range(2):
            pos[i, d] = wrapped(pos[i, d], lo[d], box_len[d], periodic[d])


@nb.njit(cache=True)
def wrapped(x, lo, length, periodic):
    """x folded into [lo, lo + length) along a periodic axis (one period at most); unchanged otherwise."""
    if periodic:
        if x < lo:
            return x + length
        if x >= lo + length:
            return x - length
    return x


@nb.njit(cache=True, parallel=True)
def kdk_kick(vel, acc, kind, n, half_dt):
    """A half kick of kick-drift-kick (leapfrog in velocity-Verlet form; e.g. Leimkuhler & Reich 2004):
    v += dt/2 a for FLUID particles; the other kinds keep their imposed velocity.

    For the viscous damping dv/dt = -lambda v the two half kicks around a drift give the amplification
    (1 - lambda dt / 2)^2 per step, stable up to lambda dt = 4, where modified Verlet with an Euler step
    every N steps is unstable beyond about 0.36 (N = 10)."""
    for i in nb.prange(n):
        if kind[i] == FLUID:
            vel[i, 0] += half_dt * acc[i, 0]
            vel[i, 1] += half_dt * acc[i, 1]


@nb.njit(cache=True, parallel=True)
def kdk_density(rho, drho, kind, n, dt):
    """The density update of kick-drift-kick: rho += dt D for FLUID and BOUNDARY particles, D evaluated at
    the new positions with the half-step velocity (sphstudy.solver.numba.step.pair_sums, density_only), so that density
    and velocity advance in turn, as positions and velocities do (symplectic for the acoustic waves)."""
    for i in nb.prange(n):
        k = kind[i]
        if k == FLUID or k == BOUNDARY:
            rho[i] += dt * drho[i]


@nb.njit(cache=True, parallel=True)
def kdk_drift(pos, vel, kind, n, dt, lo, box_len, periodic):
    """The drift of kick-drift-kick: x += dt v for every live particle (buffers and walls move with their
    imposed velocity); positions wrap along periodic axes."""
    for i in nb.prange(n):
        if kind[i] == DEAD:
            continue
        for d in range(2):
            pos[i, d] = wrapped(pos[i, d] + dt * vel[i, d], lo[d], box_len[d], periodic[d])


@nb.njit(cache=True, parallel=True)
def max_fluid_norm(vectors, kind, n):
    """Largest |v| of a per-particle vector over the fluid particles: |a|max for the force criterion,
    paper Eq. (16), and |u|max for the CFL criterion on Cs + |u|max."""
    best = np.zeros(n)
    for i in nb.prange(n):
        if kind[i] == FLUID:
            best[i] = np.sqrt(vectors[i, 0] ** 2 + vectors[i, 1] ** 2)
    return best.max() if n > 0 else 0.0


def time_step(h: float, cs: float, nu: float, max_accel: float,
              c_cfl: float = 0.25, c_visc: float = 0.125, c_force: float = 0.25) -> tuple[float, str]:
    """Time step and its limiting criterion.

    CFL: dt <= c_cfl h / Cs, paper Eq. (14) (``cs`` may be Cs + |u|max, the signal speed);
    viscous diffusion: dt <= c_visc h^2 / nu, Eq. (15);
    force per unit mass: dt <= c_force sqrt(h / |a|max), Eq. (16).  Coefficients are parameters
    (the authors' later code uses 0.0025 for the force criterion).
    """
    limits = [c_cfl * h / cs, c_visc * h * h / nu if nu > 0 else np.inf,
              c_force * np.sqrt(h / max_accel) if max_accel > 0 else np.inf]
    k = int(np.argmin(limits))
    return float(limits[k]), CRITERIA[k]
