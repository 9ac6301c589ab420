"""Particle scenes: the flow past a circular cylinder (paper Section 4.1, Figs. 2-3).

Layout along x (the flow direction), all inside the domain length L:
inflow buffer [0, b) | fluid [b, L - b) | outflow buffer [L - b, L], with b the buffer width
(whole lattice layers covering the kernel support); periodic along y with period W.
The fluid fills a square lattice of spacing dx (points at cell centres).  The cylinder is made of
``body_layers`` concentric rings at radii R - (k + 1/2) dx, each with round(2 pi r_k / dx)
equally spaced particles (alternate rings staggered by half a spacing); each ring particle holds
the mass of its share of the annulus [r_k - dx/2, r_k + dx/2], so the rings' total area equals the
annulus area exactly and the outer edge of the discrete body lies at R.  Fluid lattice points
closer than R to the centre are removed, so the fluid represents the region r >= R on average;
``numerics.surface_clearance`` (in dx, default 0) removes those closer than R + clearance dx too,
so that no fluid point starts almost on the surface, half a spacing from the outer ring.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import Case
from .registry import BOUNDARY, FLUID, INFLOW, OUTFLOW
from .solver.core import Box, Particles


@dataclass
class CylinderScene:
    particles: Particles
    box: Box
    x_in: float
    x_out: float
    x_end: float
    buffer_width: float
    center: tuple
    radius: float
    body_area_error: float  # (ring particles' area - exact annulus area) / exact; ~0 by construction
    hole_area_error: float  # (area of removed fluid lattice cells - pi R^2) / (pi R^2): the body the fluid sees
    body_surface_radius: float  # mass-weighted outer edge implied by the outer ring
    n_body: int


def cylinder_rings(center, radius, dx, layers, rho0):
    """Concentric rings of boundary particles filling the annulus [R - layers dx, R]."""
    pos, normal, depth, mass = [], [], [], []
    for k in range(layers):
        r_k = radius - (k + 0.5) * dx
        if r_k <= 0.25 * dx:
            pos.append(center)
            normal.append((1.0, 0.0))
            depth.append(radius)
            inner = max(r_k + 0.5 * dx, 0.0)
            mass.append(rho0 * math.pi * inner * inner)
            break
        count = max(int(round(2.0 * math.pi * r_k / dx)), 3)
        theta = 2.0 * math.pi * (np.arange(count) + 0.5 * (k % 2)) / count
        c, s = np.cos(theta), np.sin(theta)
        pos.extend(zip(center[0] + r_k * c, center[1] + r_k * s, strict=True))
        normal.extend(zip(c, s, strict=True))
        depth.extend([radius - r_k] * count)
        mass.extend([rho0 * 2.0 * math.pi * r_k * dx / count] * count)
    return np.array(pos), np.array(normal), np.array(depth), np.array(mass)


def cylinder_scene(case: Case, spare: float = 0.25, body: bool = True) -> CylinderScene:
    """All particles of the cylinder case, with fluid moving at U everywhere (impulsive start) or at rest
    (start=ramp).  ``body=False`` leaves the cylinder out: the same stream through an empty box (the
    open-boundary tests)."""
    dx, u, rho0 = case.dx, case.velocity, case.rho0
    xs = (np.arange(case.nx) + 0.5) * dx
    ys = (np.arange(case.ny) + 0.5) * dx
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    lattice = np.column_stack([gx.ravel(), gy.ravel()])
    cx, cy = case.center
    clearance = float(case.numerics.get("surface_clearance", 0.0)) * dx
    outside = np.hypot(lattice[:, 0] - cx, lattice[:, 1] - cy) >= (case.radius + clearance if body else -1.0)
    hole_area = (len(lattice) - np.count_nonzero(outside)) * dx * dx
    lattice = lattice[outside]
    b = case.buffer_width
    kind = np.full(len(lattice), FLUID, dtype=np.int8)
    kind[lattice[:, 0] < b] = INFLOW
    kind[lattice[:, 0] >= case.length - b] = OUTFLOW
    nf = len(lattice)
    # start=ramp: the fluid starts at rest and the run brings it to U (sphstudy.run.CylinderRun.set_inflow)
    u0 = 0.0 if case.config.get("start", "impulsive") == "ramp" else u
    flow = Particles(pos=lattice, vel=np.tile([u0, 0.0], (nf, 1)), rho=np.full(nf, rho0),
                     mass=np.full(nf, case.particle_mass), kind=kind)
    bpos, bnormal, bdepth, bmass = cylinder_rings(case.center, case.radius, dx, case.body_layers if body else 0,
                                                  rho0)
    nb_ = len(bpos)
    if not body:
        bpos, bnormal, bdepth, bmass = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    body = Particles(pos=bpos, vel=np.zeros((nb_, 2)), rho=np.full(nb_, rho0), mass=bmass,
                     kind=np.full(nb_, BOUNDARY), normal=bnormal, depth=bdepth, body=np.ones(nb_, dtype=bool))
    particles = Particles.concat(flow, body, spare=spare)
    inner = max(case.radius - case.body_layers * dx, 0.0)
    exact = math.pi * (case.radius**2 - inner**2)
    area_error = (bmass.sum() / rho0 - exact) / exact if nb_ else 0.0
    outer_ring = case.radius - 0.5 * dx
    return CylinderScene(
        particles=particles,
        box=Box(lo=(0.0, 0.0), length=(case.length, case.width), periodic=(False, True)),
        x_in=b, x_out=case.length - b, x_end=case.length, buffer_width=b,
        center=case.center, radius=case.radius, body_area_error=float(area_error),
        hole_area_error=float(hole_area / (math.pi * case.radius**2) - 1.0),
        body_surface_radius=outer_ring + 0.5 * dx, n_body=nb_,
    )
