"""The channel scene: a cylinder between two no-slip walls, fed by a parabolic (or uniform) inflow.

Layout (lengths in D; ``channel.*`` of the config): inflow buffer [-b, 0) | fluid [0, L) | outflow
buffer [L, L + b) along x, shifted by b so that x starts at 0 in the scene; the fluid fills
0 <= y <= H on the same square lattice as the stream, and below y = 0 and above y = H lie
``buffer_layers`` rows of fixed wall particles (kind BOUNDARY, not part of the reported force) along the
whole length, buffers included.  A wall particle's normal points into the fluid and its depth is its
distance below the wall surface, as for the cylinder's rings (paper Section 2.4.1, Morris et al. 1997), so
both wall models serve the flat walls too.  The inflow profile is plane Poiseuille flow with mean U
(Re, Cd and Cl are defined on it), u(y) = 6 U y (H - y) / H^2; the cylinder (when there is one) is the
stream's ring body at the centre (x, y).

With ``refinement.levels`` > 1 the fluid is coarsened as the stream's (sphstudy.scene.cylinder_scene) and the
walls and buffers are laid at the far field's spacing and h: the refined regions stay one coarse kernel support
clear of the walls (sphstudy.regions.check_refinement), so only far-field particles meet a wall, on a wall of
their own spacing.
"""
from __future__ import annotations

import math

import numpy as np

from .config import Case
from .regions import case_regions, coarsening
from .registry import BOUNDARY
from .scene import CylinderScene, StreamScene, cylinder_rings, extension_cells, fluid_lattice
from .solver.boundaries import PROFILES, perturbation_velocity
from .solver.numba.core import Box, Particles
from .solver.refinement import coarsen


def wall_rows(length: float, height: float, dx: float, layers: int, rho0: float, x0: float = 0.0,
              h: float = 0.0) -> Particles:
    """The two walls: ``layers`` rows below y = 0 and above y = height, spaced dx along x in [x0, x0 + length),
    each particle of smoothing length ``h`` (0: the run's)."""
    xs = x0 + (np.arange(int(round(length / dx))) + 0.5) * dx
    pos, normal, depth = [], [], []
    for k in range(layers):
        d = (k + 0.5) * dx
        for y, ny in ((-d, 1.0), (height + d, -1.0)):
            pos.append(np.column_stack([xs, np.full_like(xs, y)]))
            normal.append(np.tile([0.0, ny], (len(xs), 1)))
            depth.append(np.full(len(xs), d))
    pos = np.concatenate(pos)
    n = len(pos)
    return Particles(pos=pos, vel=np.zeros((n, 2)), rho=np.full(n, rho0), mass=np.full(n, rho0 * dx * dx),
                     kind=np.full(n, BOUNDARY), normal=np.concatenate(normal), depth=np.concatenate(depth),
                     body=np.zeros(n, dtype=bool), h=np.full(n, h))


def channel_layout(case: Case, spare: float = 0.25, body: bool = True) -> CylinderScene:
    """All particles of the channel case, the fluid moving with the inflow profile (impulsive start) or at
    rest (start=ramp); ``body`` False, or ``channel.cylinder`` false, leaves the cylinder out."""
    ch = case.config["channel"]
    body = body and bool(ch["cylinder"])
    dx, u, rho0 = case.dx, case.velocity, case.rho0
    height = case.width
    b = case.buffer_width
    lattice, kind, mass, hole_area = fluid_lattice(case, body)
    profile = PROFILES[ch["profile"]]
    s = lattice[:, 1] / height
    factor = 6.0 * s * (1.0 - s) if profile == PROFILES["parabolic"] else np.ones(len(lattice))
    u0 = 0.0 if case.config.get("start", "impulsive") == "ramp" else u
    vel = np.column_stack([u0 * factor, np.zeros(len(lattice))])
    flow = Particles(pos=lattice, vel=vel, rho=np.full(len(lattice), rho0),
                     mass=mass, kind=kind)
    outward = extension_cells(case) * dx
    regions = case_regions(case)
    coarse = coarsening(case.config)
    if regions is not None:
        flow.h[: flow.n] = case.h
        coarsen(flow, regions, case.h, np.array([-outward, 0.0]))
    far_dx = dx * coarse
    walls = wall_rows(case.length + 2 * outward, height, far_dx, case.buffer_layers, rho0, x0=-outward,
                      h=case.h * coarse if regions is not None else 0.0)
    bpos, bnormal, bdepth, bmass = cylinder_rings(case.center, case.radius, dx, case.body_layers, rho0)
    if not body:
        bpos, bnormal, bdepth, bmass = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    nb_ = len(bpos)
    cylinder = Particles(pos=bpos, vel=np.zeros((nb_, 2)), rho=np.full(nb_, rho0), mass=bmass,
                         kind=np.full(nb_, BOUNDARY), normal=bnormal, depth=bdepth, body=np.ones(nb_, dtype=bool))
    particles = Particles.concat(flow, walls, cylinder, spare=spare)
    inner = max(case.radius - case.body_layers * dx, 0.0)
    exact = math.pi * (case.radius**2 - inner**2)
    thickness = case.buffer_layers * far_dx
    return CylinderScene(
        particles=particles,
        box=Box(lo=(-outward, -thickness), length=(case.length + 2 * outward, height + 2 * thickness),
                periodic=(False, False)),
        x_in=case.buffer_layers * dx, x_out=case.length - case.buffer_layers * dx, x_end=case.length + outward,
        buffer_width=b,
        center=case.center, radius=case.radius,
        body_area_error=float((bmass.sum() / rho0 - exact) / exact) if nb_ else 0.0,
        hole_area_error=float(hole_area / (math.pi * case.radius**2) - 1.0) if body else 0.0,
        body_surface_radius=case.radius, n_body=nb_, has_body=body, profile_code=profile,
        fluid_y0=0.0, fluid_height=height, bin_supports=2.0, far_dx=far_dx,
    )


class ChannelScene(StreamScene):
    """The channel as a run sees it: the particles of :func:`channel_layout`, and after every step the same
    boundary updates as the stream's, carrying the inflow profile (sphstudy.scene.StreamScene).

    Between walls a uniform cross-stream push would stand as a pressure, so here ``numerics.perturb_amplitude``
    spins the body instead (the brief rotation of Braza, Chassaing & Ha Minh 1986): its surface moves
    counter-clockwise at amplitude U sin^2(pi s) over s in [0, 1] of ``perturb_start`` + ``perturb_time``
    (sphstudy.solver.boundaries.perturbation_velocity), which puts a circulation, and so a lift, on the
    starting wake; the body's particles carry that velocity in the wall conditions and stay in place."""

    def __init__(self, case: Case, body: bool = True):
        super().__init__(case, body)
        self.spin, self.perturbation = self.perturbation, None
        self.spin_over = self.spin is None or not self.layout.has_body

    @staticmethod
    def build_layout(case: Case, body: bool) -> CylinderScene:
        return channel_layout(case, body=body)

    def update(self, backend) -> None:
        super().update(backend)
        if self.spin_over:
            return
        start, duration, _ = self.spin
        surface_speed = perturbation_velocity(backend.time, *self.spin)[0]
        backend.spin_body(self.layout.center, surface_speed / self.layout.radius)
        self.spin_over = backend.time >= start + duration
