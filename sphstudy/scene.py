"""The stream scene: the flow past a circular cylinder in a laterally periodic stream (paper Section 4.1,
Figs. 2-3), its particles and its boundary updates.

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
``numerics.fluid_start=rings`` starts the fluid next to the body on ``body_layers`` rings of its own, at
radii R + (k + 1/2) dx (staggered against the body's), and the lattice beyond R + body_layers dx: the fluid
around the body then starts the same at every D/dx, where the lattice's points fall differently on the
surface from one D/dx to the next.  ``numerics.fluid_start=relaxed`` starts from the lattice and packs the
fluid within ``numerics.relax_radius`` D of the surface against the fixed body and walls before the run
(``relaxed_start``, sphstudy.solver.packing), so that the arrangement next to the surface follows the
geometry, not the lattice, over a region as large as the recirculation bubble.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import Case
from .regions import case_regions, coarsening
from .registry import BOUNDARY, EOS, FLUID, INFLOW, KERNELS, OUTFLOW
from .solver.boundaries import perturbation_velocity, ramp_velocity
from .solver.numba.core import Box, Particles
from .solver.packing import relax_fluid
from .solver.refinement import coarsen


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
    has_body: bool = True  # False: the stream (or channel) without the cylinder
    profile_code: int = 0  # the inflow profile (sphstudy.solver.boundaries.PROFILES)
    fluid_y0: float = 0.0  # the fluid's lateral extent, over which the inflow profile and the
    fluid_height: float = 0.0  # characteristic buffers' bins are laid out
    bin_supports: float = 4.0  # width of a characteristic buffer bin, in kernel supports
    far_dx: float = 0.0  # the spacing of the buffers and the far field (refinement's coarsest; 0: the run's dx)


def ring(center, r, dx, stagger, rho0):
    """One ring of round(2 pi r / dx) equally spaced particles at radius r (turned by ``stagger`` of a spacing),
    each with the mass of its share of the annulus [r - dx/2, r + dx/2]: (cos, sin, mass per particle)."""
    count = max(int(round(2.0 * math.pi * r / dx)), 3)
    theta = 2.0 * math.pi * (np.arange(count) + stagger) / count
    return np.cos(theta), np.sin(theta), rho0 * 2.0 * math.pi * r * dx / count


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
        c, s, m = ring(center, r_k, dx, 0.5 * (k % 2), rho0)
        pos.extend(zip(center[0] + r_k * c, center[1] + r_k * s, strict=True))
        normal.extend(zip(c, s, strict=True))
        depth.extend([radius - r_k] * len(c))
        mass.extend([m] * len(c))
    return np.array(pos), np.array(normal), np.array(depth), np.array(mass)


def fluid_rings(center, radius, dx, layers, rho0):
    """Concentric rings of fluid filling the annulus [R, R + layers dx] (``numerics.fluid_start=rings``), each
    staggered by half a spacing against the ring inside it: (positions, masses)."""
    pos, mass = [], []
    for k in range(layers):
        r_k = radius + (k + 0.5) * dx
        c, s, m = ring(center, r_k, dx, 0.5 * ((k + 1) % 2), rho0)
        pos.extend(zip(center[0] + r_k * c, center[1] + r_k * s, strict=True))
        mass.extend([m] * len(c))
    return np.array(pos).reshape(-1, 2), np.array(mass)


def fluid_lattice(case: Case, body: bool):
    """The fluid's points: the centres of the nx x ny cells of spacing dx, less those closer to the cylinder's
    centre than R (plus ``numerics.surface_clearance`` dx) when there is a body, or with ``numerics.fluid_start``
    rings the body's fluid rings (``fluid_rings``) and the lattice beyond them; their kinds by the buffer
    thresholds (INFLOW before x = b, OUTFLOW from L - b); their masses; and the area removed for the body."""
    dx = case.dx
    outward = extension_cells(case)
    xs = (np.arange(-outward, case.nx + outward) + 0.5) * dx
    ys = (np.arange(case.ny) + 0.5) * dx
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    lattice = np.column_stack([gx.ravel(), gy.ravel()])
    cx, cy = case.center
    clearance = float(case.numerics.get("surface_clearance", 0.0)) * dx
    rings = body and case.numerics.get("fluid_start", "lattice") == "rings"
    if rings:
        clearance = case.body_layers * dx
    outside = np.hypot(lattice[:, 0] - cx, lattice[:, 1] - cy) >= (case.radius + clearance if body else -1.0)
    hole_area = (len(lattice) - np.count_nonzero(outside)) * dx * dx
    lattice = lattice[outside]
    mass = np.full(len(lattice), case.particle_mass)
    if rings:
        ring_pos, ring_mass = fluid_rings(case.center, case.radius, dx, case.body_layers, case.rho0)
        lattice = np.concatenate([lattice, ring_pos])
        mass = np.concatenate([mass, ring_mass])
        hole_area -= float(ring_mass.sum()) / case.rho0
    b = case.buffer_layers * dx  # the thresholds; refined buffers reach further out (``extension_cells``)
    kind = np.full(len(lattice), FLUID, dtype=np.int8)
    kind[lattice[:, 0] < b] = INFLOW
    kind[lattice[:, 0] >= case.length - b] = OUTFLOW
    return lattice, kind, mass, hole_area


def extension_cells(case: Case) -> int:
    """Lattice columns the buffers reach beyond each end of the domain: with refinement they hold whole layers of
    the coarsest spacing (``case.buffer_width``), the thresholds staying where one spacing puts them, so that the
    refined run's fluid is the uniform run's."""
    return int(round((case.buffer_width - case.buffer_layers * case.dx) / case.dx))


def cylinder_scene(case: Case, spare: float = 0.25, body: bool = True) -> CylinderScene:
    """All particles of the cylinder case, with fluid moving at U everywhere (impulsive start) or at rest
    (start=ramp).  ``body=False`` leaves the cylinder out: the same stream through an empty box (the
    open-boundary tests)."""
    dx, u, rho0 = case.dx, case.velocity, case.rho0
    lattice, kind, mass, hole_area = fluid_lattice(case, body)
    b = case.buffer_layers * dx
    outward = extension_cells(case) * dx
    nf = len(lattice)
    # start=ramp: the fluid starts at rest and the run brings it to U (StreamScene.set_inflow)
    u0 = 0.0 if case.config.get("start", "impulsive") == "ramp" else u
    flow = Particles(pos=lattice, vel=np.tile([u0, 0.0], (nf, 1)), rho=np.full(nf, rho0),
                     mass=mass, kind=kind, h=np.full(nf, case.h))
    regions = case_regions(case)
    if regions is not None:
        coarsen(flow, regions, case.h, np.array([-outward, 0.0]))
    bpos, bnormal, bdepth, bmass = cylinder_rings(case.center, case.radius, dx, case.body_layers if body else 0,
                                                  rho0)
    nb_ = len(bpos)
    if not body:
        bpos, bnormal, bdepth, bmass = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    body = Particles(pos=bpos, vel=np.zeros((nb_, 2)), rho=np.full(nb_, rho0), mass=bmass,
                     kind=np.full(nb_, BOUNDARY), normal=bnormal, depth=bdepth, body=np.ones(nb_, dtype=bool),
                     h=np.full(nb_, case.h))
    particles = Particles.concat(flow, body, spare=spare)
    inner = max(case.radius - case.body_layers * dx, 0.0)
    exact = math.pi * (case.radius**2 - inner**2)
    area_error = (bmass.sum() / rho0 - exact) / exact if nb_ else 0.0
    outer_ring = case.radius - 0.5 * dx
    return CylinderScene(
        particles=particles,
        box=Box(lo=(-outward, 0.0), length=(case.length + 2 * outward, case.width), periodic=(False, True)),
        x_in=b, x_out=case.length - b, x_end=case.length + outward, buffer_width=case.buffer_width,
        center=case.center, radius=case.radius, body_area_error=float(area_error),
        hole_area_error=float(hole_area / (math.pi * case.radius**2) - 1.0),
        body_surface_radius=outer_ring + 0.5 * dx, n_body=nb_, has_body=body, fluid_y0=0.0, fluid_height=case.width,
        far_dx=dx * coarsening(case.config),
    )


def relax_reach(case: Case, radius: float) -> float:
    """How far from the body's centre the packed start reaches: the surface plus ``numerics.relax_radius`` D, and
    with refinement no farther than one kernel support inside level 0's circle, so that every particle the packing
    moves sees only level-0 neighbours, on which its one smoothing length is consistent (sphstudy.regions: the
    circle holds at least two supports of fluid beyond the surface)."""
    reach = radius + float(case.numerics["relax_radius"]) * case.diameter
    if coarsening(case.config) > 1:
        reach = min(reach, float(case.config["refinement"]["radius"]) * case.diameter - case.support)
    return reach


def relaxed_start(case: Case, layout: CylinderScene) -> dict:
    """With ``numerics.fluid_start=relaxed`` and a body: pack the layout's fluid within ``relax_reach`` of the
    body's centre (sphstudy.solver.packing.relax_fluid, in place); returns the sweeps taken, the largest shift of
    the last sweep in dx and the reach beyond the surface in D, for the run's summary (empty otherwise)."""
    num = case.numerics
    if not layout.has_body or num.get("fluid_start", "lattice") != "relaxed":
        return {}
    reach = relax_reach(case, layout.radius)
    sweeps, residual = relax_fluid(layout.particles, layout.box, KERNELS.code(case.kernel), case.h, case.support,
                                   case.rho0, case.dx, layout.center, reach, max_sweeps=int(num["relax_sweeps"]))
    return {"relax_sweeps": sweeps, "relax_residual": residual, "relax_reach": (reach - layout.radius) / case.diameter}


class StreamScene:
    """The paper's scene as a run sees it: the particles of :func:`cylinder_scene` and, after every step,
    its boundary updates (paper Section 4.1): the inflow velocity (rising over ``numerics.ramp_time`` with
    ``start=ramp``), the buffer particles' role changes at the thresholds, and with
    ``open_boundary=characteristic`` the buffers' state from the fluid beside them.  It counts the mass
    that crosses the thresholds.  Geometry attributes (``x_in``, ``center``, ...) are the layout's."""

    def __init__(self, case: Case, body: bool = True):
        self.case = case
        self.layout = self.build_layout(case, body)
        self.relaxation = relaxed_start(case, self.layout)
        num = case.numerics
        self.characteristic = case.config["open_boundary"] == "characteristic"
        t_unit = case.diameter / case.velocity
        self.ramp_time = float(num["ramp_time"]) * t_unit if case.config["start"] == "ramp" else 0.0
        # (start, duration, amplitude) of the cross-stream push, dimensional; None without one
        self.perturbation = (float(num["perturb_start"]) * t_unit, float(num["perturb_time"]) * t_unit,
                             float(num["perturb_amplitude"]) * case.velocity) if num["perturb_amplitude"] else None
        # per lateral bin, the characteristic buffers' state (sphstudy.solver.boundaries.characteristic_state)
        # bins four kernel supports wide: the strip beside a threshold is one lattice column (a wider strip lags
        # the wave it averages: a pulse's reflection was 7.4 % with the buffer width, 4.7 % with one column)
        # and at least one and a half rows of the buffers' spacing, so that every bin holds buffer particles
        width = max(self.layout.bin_supports * case.support, 1.5 * (self.layout.far_dx or case.dx))
        bins = max(int(self.layout.fluid_height / width), 1)
        self.boundary_state = np.zeros((bins, 6))
        self.outlet_rate = float(num["outlet_sigma"]) * case.cs * (1.0 - case.mach**2) / case.length
        self.eos_code = EOS.code(case.eos)
        self.outflow_rho = case.rho0 if num["outflow_density"] == "rho0" else -1.0
        self.keep_volume = num["buffer_mass"] == "volume"
        self.mass_in = 0.0
        self.mass_out = 0.0

    @staticmethod
    def build_layout(case: Case, body: bool) -> CylinderScene:
        return cylinder_scene(case, body=body)

    def __getattr__(self, name):
        if name == "layout":
            raise AttributeError(name)
        return getattr(self.layout, name)

    def body(self) -> tuple[tuple, float] | None:
        """Centre and radius of the body whose force is reported (None without one)."""
        return (self.layout.center, self.layout.radius) if self.layout.has_body else None

    def summary(self) -> dict:
        sc = self.layout
        return {"n_body": sc.n_body, "body_area_error": sc.body_area_error, "hole_area_error": sc.hole_area_error,
                "n_initial": int(sc.particles.n), **self.relaxation}

    def start(self, backend) -> None:
        if self.ramp_time > 0 or self.perturbation:
            self.set_inflow(backend, 0.0)

    def set_inflow(self, backend, t: float) -> float:
        """The inflow velocity at time t (start=ramp: rising to U over ramp_time, the fluid pushed along by
        the same acceleration as a body force); returns it.  During the ramp the paper's outlet moves
        at it too, since its particles would otherwise stay frozen at the rest they started from.  The
        cross-stream push of ``numerics.perturb_amplitude`` is the body force's y component."""
        c = self.case
        if self.ramp_time <= 0 and not self.perturbation:
            return c.velocity
        u_in, du = ramp_velocity(t, self.ramp_time, c.velocity)
        dv = perturbation_velocity(t, *self.perturbation)[1] if self.perturbation else 0.0
        backend.set_body_accel(du, dv)
        if 0 < self.ramp_time and t <= self.ramp_time:
            sc = self.layout
            kinds = (INFLOW,) if self.characteristic else (INFLOW, OUTFLOW)
            backend.impose_inflow(kinds, u_in, sc.profile_code, sc.fluid_y0, sc.fluid_height)
        return u_in

    def update(self, backend) -> None:
        """The boundary updates after a step; compacts the backend's rows when over 5 % are DEAD."""
        c, sc = self.case, self.layout
        backend.ensure_room(c.ny + 1)  # at most one new inflow column per step
        u_in = self.set_inflow(backend, backend.time)
        m_in, m_out, removed = backend.update_buffers(
            sc.x_in, sc.x_out, sc.x_end, sc.buffer_width, u_in, c.rho0, self.outflow_rho, sc.profile_code,
            sc.fluid_y0, sc.fluid_height, self.keep_volume)
        if m_in > 0.0:
            # particles that just entered the fluid have no right-hand side yet (buffer rows get none):
            # kick-drift-kick must not start their first step from a zero acceleration
            backend.invalidate_rhs()
        if self.characteristic:
            strip = sc.far_dx or c.dx  # one column of the buffers' spacing
            backend.characteristic_state(sc.x_in, sc.x_out, strip, sc.fluid_y0, sc.fluid_height, u_in, self.eos_code,
                                         c.rho0, c.cs, c.p0, self.outlet_rate * backend.dt, self.boundary_state,
                                         sc.profile_code, self.keep_volume)
        self.mass_in += m_in
        self.mass_out += m_out
        if removed and backend.dead_count() > 0.05 * backend.n:
            backend.compact()

    def take_mass_flux(self) -> tuple[float, float]:
        """The mass that entered and left the fluid since the last call."""
        out = (self.mass_in, self.mass_out)
        self.mass_in = self.mass_out = 0.0
        return out

    def state(self) -> dict:
        return {"boundary_state": self.boundary_state.copy(), "mass_crossed": np.array([self.mass_in, self.mass_out])}

    def restore(self, d) -> None:
        self.boundary_state[:] = d["boundary_state"]
        self.mass_in, self.mass_out = (float(x) for x in d["mass_crossed"])
