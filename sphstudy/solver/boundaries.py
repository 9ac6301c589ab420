"""Open boundaries: inflow and outflow buffers after Federico et al. (2012), paper Section 2.4.2, and the
non-reflecting buffer state of ``open_boundary=characteristic``."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .physics import pressure
from .walls import inverse_pressure

FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4

#: inflow profiles by code: the inflow velocity at height y is u_in times inflow_factor(code, y, ...)
PROFILES = {"uniform": 0, "parabolic": 1}


@nb.njit(cache=True)
def inflow_factor(profile_code, y, y0, height):
    """The inflow velocity at height y over its mean: 1 (uniform), or 6 s (1 - s) with s = (y - y0) / height
    (parabolic: plane Poiseuille flow between walls at y0 and y0 + height, mean 1, maximum 3/2)."""
    if profile_code == 0:
        return 1.0
    s = (y - y0) / height
    return 6.0 * s * (1.0 - s)


def inflow_row(i, j, pos, vel, rho, vel_prev, rho_prev, mass, kind, normal, depth, body, buffer_width, u_in,
               rho_in, profile_code, y0, height, keep_volume):
    """Row j: the new INFLOW particle buffer_width upstream of particle i, which entered the fluid
    (``update_buffers``, whose docstring gives the rule), every field written.  Plain Python, compiled for the
    CPU (``nb.njit``) and the GPU (``cuda.jit(device=True)``, sphstudy.solver.cuda.update)."""
    pos[j, 0] = pos[i, 0] - buffer_width
    pos[j, 1] = pos[i, 1]
    u_new = u_in * inflow_factor(profile_code, pos[i, 1], y0, height)
    vel[j, 0] = u_new
    vel[j, 1] = 0.0
    vel_prev[j, 0] = u_new
    vel_prev[j, 1] = 0.0
    rho[j] = rho_in
    rho_prev[j] = rho_in
    if keep_volume:
        mass[j] = mass[i] / rho[i] * rho_in
    else:
        mass[j] = mass[i]
    kind[j] = INFLOW
    normal[j, 0] = 0.0
    normal[j, 1] = 0.0
    depth[j] = 0.0
    body[j] = False


_inflow_row_cpu = nb.njit(cache=True)(inflow_row)


def characteristic_row(i, pos, vel, rho, kind, y_lo, width, u_in, eos_code, rho0, cs, p0, state, profile_code, mass,
                       keep_volume):
    """Buffer particle i's velocity and density from the bins' state (the last pass of
    ``characteristic_state``, whose docstring gives the rules), its mass scaled with the density where
    ``keep_volume``.  Plain Python, compiled for the CPU (``nb.njit``) and the GPU (``cuda.jit(device=True)``,
    sphstudy.solver.cuda.update)."""
    nbins = state.shape[0]
    bin_ = min(max(int((pos[i, 1] - y_lo) / width * nbins), 0), nbins - 1)
    if kind[i] == INFLOW:
        vel[i, 0] = u_in * inflow_factor(profile_code, pos[i, 1], y_lo, width)
        vel[i, 1] = 0.0
        rho_new = inverse_pressure(eos_code, state[bin_, 3], rho0, cs, p0)
    else:
        if profile_code != 0:
            vel[i, 0] = u_in * inflow_factor(profile_code, pos[i, 1], y_lo, width) + state[bin_, 0]
        else:
            vel[i, 0] = state[bin_, 0]
        vel[i, 1] = state[bin_, 1]
        rho_new = inverse_pressure(eos_code, state[bin_, 2], rho0, cs, p0)
    if keep_volume:
        mass[i] = mass[i] / rho[i] * rho_new
    rho[i] = rho_new


_characteristic_row_cpu = nb.njit(cache=True)(characteristic_row)


@nb.njit(cache=True)
def update_buffers(pos, vel, rho, vel_prev, rho_prev, mass, kind, normal, depth, body, n, x_in, x_out, x_end,
                   buffer_width, u_in, rho_in, rho_out, profile_code, y0, height, keep_volume):
    """Change particle roles at the thresholds, in place.

    An INFLOW particle that passes x_in becomes FLUID and a new INFLOW particle with velocity
    u_in (times the profile's factor at its height, ``inflow_factor``) and density rho_in is created
    buffer_width upstream of it, so the inflow lattice stays
    regular; a FLUID particle that passes x_out becomes OUTFLOW and keeps its velocity and density
    from then on (paper Section 2.4.2), or, with ``rho_out`` > 0, keeps its velocity and takes the
    density rho_out: the outlet then holds the pressure P(rho_out), one of the "specific outflow
    conditions" the paper allows (Federico et al. 2012 impose the pressure at their outlet); an
    OUTFLOW particle past x_end is removed (DEAD).
    New particles are appended at rows n, n+1, ...; the caller guarantees the capacity.  Every field of
    such a row is written, the wall ones (normal, depth, body flag) reset, since the row may have held a
    boundary particle before a compaction.  The new particle takes its parent's mass, or with
    ``keep_volume`` its parent's volume m / rho at the density rho_in (``numerics.buffer_mass=volume``).
    Returns (new n, mass that entered the fluid, mass that left the fluid, removed count).
    """
    n_new = n
    mass_in = 0.0
    mass_out = 0.0
    removed = 0
    for i in range(n):
        k = kind[i]
        if k == INFLOW:
            if pos[i, 0] >= x_in:
                kind[i] = FLUID
                mass_in += mass[i]
                _inflow_row_cpu(i, n_new, pos, vel, rho, vel_prev, rho_prev, mass, kind, normal, depth, body,
                                buffer_width, u_in, rho_in, profile_code, y0, height, keep_volume)
                n_new += 1
        elif k == FLUID:
            if pos[i, 0] >= x_out:
                kind[i] = OUTFLOW
                mass_out += mass[i]
                if rho_out > 0.0:
                    rho[i] = rho_out
                    rho_prev[i] = rho_out
        elif k == OUTFLOW:
            if pos[i, 0] >= x_end:
                kind[i] = DEAD
                removed += 1
    return n_new, mass_in, mass_out, removed



@nb.njit(cache=True)
def characteristic_state(pos, vel, rho, kind, n, x_in, x_out, strip, y_lo, width, u_in, eos_code, rho0, cs, p0,
                         relax_dt, state, profile_code, mass, keep_volume):
    """Set the buffer particles' velocity and density for ``open_boundary=characteristic``, in place.

    The fluid in a strip of width ``strip`` beside each threshold is averaged per lateral bin (the bins of
    ``state``; a bin with no fluid keeps its values).

    Inflow (Lastiwka, Basa & Quinlan 2009): u = (u_in f(y), 0) imposed (f the profile, ``inflow_factor``),
    the pressure extrapolated from the fluid (zero gradient), so the inlet does not fix the pressure level
    and the domain cannot be pumped.

    Outflow: u and v extrapolated from the fluid; the pressure through the incoming characteristic
    J- = p - rho0 Cs (u - u_in), which an outgoing wave does not change and which relaxes toward the
    reference state: d J- / dt = -K (p - P(rho0)), K = sigma Cs (1 - M^2) / L (the partially non-reflecting
    outlet of Poinsot & Lele 1992, J. Comput. Phys. 101, Eq. (40); with SPH buffers, Negi, Ramachandran &
    Haftu 2020).  The velocity is taken relative to the imposed inflow u_in so that a change of the whole
    stream (the ramped start) is not read as a wave; across a profile f the outlet extrapolates the fluid's
    departure from u_in f(y) instead, and imposes u_in f(y) plus it.  The buffer holds one value per bin: continuing the
    strip's streamwise gradient into it reflected a pulse far more (84 % against 5 %), and so did the
    zero-gradient pressure (24 %).  ``relax_dt`` is K dt.
    Densities follow from the inverse EOS.  A buffer particle keeps its mass, or with ``keep_volume``
    (``numerics.buffer_mass=volume``) its volume m / rho, its mass following the density set here: the
    pressure term of Eq. (2) weighs a neighbour by m_b / rho_b, its volume, and with the mass fixed a buffer
    whose density comes from the pressure, not from its particles' spacing, puts a volume error times P0
    into the fluid beside it (measured: the beta 1.0 runs, docs/schemes.md).  ``state`` columns: outlet u,
    v, p, inlet p, the u_in when the bin last had fluid, initialised (0/1); the first call initialises the
    outlet state from the fluid.
    """
    nbins = state.shape[0]
    # across a profile the outlet carries the fluid's departure from it (the bin's velocity would smear the
    # shear across the bin: measured in plane Poiseuille flow, 7-9 % off near the outlet)
    deviation = profile_code != 0
    sums = np.zeros((nbins, 6))
    for i in range(n):
        if kind[i] != 0:
            continue
        x = pos[i, 0]
        if x < x_in + strip:
            side = 0
        elif x >= x_out - strip:
            side = 1
        else:
            continue
        bin_ = int((pos[i, 1] - y_lo) / width * nbins)
        bin_ = min(max(bin_, 0), nbins - 1)
        r = rho[i]
        if r <= 0.0:
            continue
        p = pressure(eos_code, r, rho0, cs, p0)
        if side == 0:
            sums[bin_, 0] += 1.0
            sums[bin_, 1] += p
        else:
            sums[bin_, 2] += 1.0
            if deviation:
                sums[bin_, 3] += vel[i, 0] - u_in * inflow_factor(profile_code, pos[i, 1], y_lo, width)
            else:
                sums[bin_, 3] += vel[i, 0]
            sums[bin_, 4] += vel[i, 1]
            sums[bin_, 5] += p
    characteristic_update(sums, state, u_in, eos_code, rho0, cs, p0, relax_dt, profile_code)
    apply_characteristic(pos, vel, rho, kind, n, y_lo, width, u_in, eos_code, rho0, cs, p0, state, profile_code,
                         mass, keep_volume)


@nb.njit(cache=True)
def apply_characteristic(pos, vel, rho, kind, n, y_lo, width, u_in, eos_code, rho0, cs, p0, state, profile_code,
                         mass, keep_volume):
    """The buffer particles' velocity and density from the bins' state (``characteristic_row`` on each)."""
    for i in range(n):
        k_ = kind[i]
        if k_ == INFLOW or k_ == OUTFLOW:
            _characteristic_row_cpu(i, pos, vel, rho, kind, y_lo, width, u_in, eos_code, rho0, cs, p0, state,
                                    profile_code, mass, keep_volume)


@nb.njit(cache=True)
def characteristic_update(sums, state, u_in, eos_code, rho0, cs, p0, relax_dt, profile_code):
    """The bins' state of ``open_boundary=characteristic`` from the strips' sums (the middle pass of
    ``characteristic_state``, whose docstring gives the rules; each backend sums the strips its own way):
    ``sums`` columns are the inlet count and pressure sum, the outlet count and sums of u (or its departure
    from the profile), v and p."""
    deviation = profile_code != 0
    nbins = state.shape[0]
    p_ref = pressure(eos_code, rho0, rho0, cs, p0)
    first = state[0, 5] == 0.0
    for k in range(nbins):
        # per bin: an empty bin has missed the changes since its last fluid (a departure has no reference)
        du_ref = 0.0 if deviation else u_in - state[k, 4]
        if sums[k, 0] > 0.0:
            state[k, 3] = sums[k, 1] / sums[k, 0]
        elif first:
            state[k, 3] = p_ref
        if sums[k, 2] > 0.0:
            u_new = sums[k, 3] / sums[k, 2]
            v_new = sums[k, 4] / sums[k, 2]
            if first:
                state[k, 2] = sums[k, 5] / sums[k, 2]
            else:
                state[k, 2] += rho0 * cs * (u_new - state[k, 0] - du_ref) - relax_dt * (state[k, 2] - p_ref)
            state[k, 0] = u_new
            state[k, 1] = v_new
            state[k, 4] = u_in
        elif first:
            state[k, 0] = 0.0 if deviation else u_in
            state[k, 1] = 0.0
            state[k, 2] = p_ref
            state[k, 4] = u_in
    state[:, 5] = 1.0


@nb.njit(cache=True)
def impose_velocity(vel, kind, n, which, u):
    """Set the x velocity of every particle of kind ``which`` to u (the inflow of a ramped start)."""
    for i in range(n):
        if kind[i] == which:
            vel[i, 0] = u
            vel[i, 1] = 0.0


@nb.njit(cache=True)
def impose_profile(vel, pos, kind, n, which, u, profile_code, y0, height):
    """Set the velocity of every particle of kind ``which`` to (u f(y), 0), f the inflow profile."""
    for i in range(n):
        if kind[i] == which:
            vel[i, 0] = u * inflow_factor(profile_code, pos[i, 1], y0, height)
            vel[i, 1] = 0.0


def ramp_velocity(t: float, ramp_time: float, u: float) -> tuple[float, float]:
    """Inflow velocity and its rate of change for ``start=ramp``: U (1 - cos(pi t / T)) / 2 for t < T, then U."""
    if ramp_time <= 0 or t >= ramp_time:
        return u, 0.0
    phase = math.pi * t / ramp_time
    return 0.5 * u * (1.0 - math.cos(phase)), 0.5 * u * math.pi / ramp_time * math.sin(phase)


def perturbation_velocity(t: float, start: float, duration: float, amplitude: float) -> tuple[float, float]:
    """Cross-stream velocity of the start's perturbation and its rate of change: amplitude sin^2(pi s),
    s = (t - start) / duration in [0, 1], else 0.  A pulse that returns to rest, so that only the wake's own
    instability keeps what it started (the brief cross-flow or rotation of the body that finite-volume studies of
    shedding use, e.g. Braza, Chassaing & Ha Minh 1986; here as a uniform body force on the fluid)."""
    if duration <= 0 or amplitude == 0 or t <= start or t >= start + duration:
        return 0.0, 0.0
    phase = math.pi * (t - start) / duration
    return amplitude * math.sin(phase) ** 2, amplitude * math.pi / duration * math.sin(2.0 * phase)
