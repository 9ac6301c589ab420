"""The schema of a run's configuration: the public parameters and the numerical choices, with their
defaults (the one source of them; the Hydra schema and the solver's settings read these)."""
from __future__ import annotations

from dataclasses import dataclass, field

from .registry import SCHEME_SLOTS

#: forms of the delta-SPH term (Numerics.delta_form)
DELTA_FORMS = ("molteni", "antuono")

#: how the force history is sampled (Numerics.force_sampling)
FORCE_SAMPLING = ("interval_mean", "instant")


@dataclass
class Numerics:
    """Numerical choices the paper leaves open (docs/numerics.md), each a parameter."""

    # modified Verlet: an Euler step every this many steps (Monaghan 1994).  40 is common, but the
    # leapfrog parasitic mode grows under the viscous term: at D/dx = 10, Re = 20 fluid pairs merged in
    # front of the cylinder by t* = 4 with 40 (smallest pair distance 0.03 dx); 10 was stable there.
    euler_period: int = 10
    # cap of the mirrored no-slip velocity factor beta = 1 + d_b / d_a (Morris et al. 1997: 1.5).  The wall
    # lies dx/2 above the first boundary layer, so the first fluid layer has beta >= 2 and 1.5 always
    # binds: the wall slips a little (Poiseuille 4.5 % low at 20 across, 0.4 % with 10; the cylinder's
    # viscous Cd 11 % lower than with 10 at Re 20, D/dx 10).  A larger cap makes the near-wall viscous term
    # stiff: with 10, Re 20, D/dx 20 fluid entered the cylinder by t* = 0.1 (beta lambda dt ~ 1.3).
    beta_max: float = 1.5
    c_cfl: float = 0.25  # paper Eq. (14)
    # paper Eq. (15) prints 0.125; with modified Verlet the leapfrog's parasitic mode grows on the viscous
    # term by about (1 + lambda dt) per step, lambda ~ 5.6 nu / h^2 (quintic, h = 1.1 dx): Poiseuille blew
    # up within 30 steps at 0.125 and after 2000 at 0.0375, and was stable at 0.025.
    c_visc: float = 0.025
    c_force: float = 0.25  # paper Eq. (16)
    # density re-initialisation every density_filter_period steps (sphstudy.solver.filters): "none" is the
    # paper's pure Eq. (1), "shepard" a normalised kernel average, "summation" rho = sum_b m_b W_ab.
    # Measured at D/dx 12 (20), Re 60: with "none" the fluid particle count upstream of the body grew
    # (number density +13 % by t* = 8 at D/dx 20) while Eq. (1)'s density fell; with "shepard" the count
    # fell 15 % by t* = 30 and the viscous Cd with it (0.65 -> 0.14); with "summation" every 10 steps the
    # count stayed within 1 % and the viscous Cd steady at 0.52-0.55; every step let density errors grow.
    density_filter: str = "summation"
    density_filter_period: int = 10
    # density of the body's fixed particles (sphstudy.solver.filters.BODY_DENSITY): "continuity" is the
    # paper's Eq. (1) on them; "fluid_average" the Shepard average of the fluid beside them (Adami et al. 2012)
    body_density: str = "continuity"
    # density an outflow particle takes at the threshold: "frozen" keeps the fluid's (the paper, Section
    # 2.4.2), "rho0" imposes rho0, i.e. the pressure P0, at the outlet (with "frozen" the fluid count grew 2 %
    # by t* 30 at D/dx 12, Re 60; with "rho0" it held within 0.4 % there, but at D/dx 30 a domain-wide mass
    # oscillation grew from t* 24 on: count +-3 %, Cd 0.4-5.2; the outlet has nothing to damp it)
    outflow_density: str = "frozen"
    # Fickian particle shifting of the fluid (sphstudy.solver.shifting, Sun et al. 2017), not in the paper:
    # it makes Taylor-Green at Re 100 pass (tests/test_taylor_green.py) but on the default cylinder case it
    # lost 5 % of the fluid and made Cd noisier (Cd 2.75 +- 1.07 against 2.78 +- 0.14, t* 18-30)
    shifting: str = "none"
    # D = shift_coef h |u|max dt of both shifts (shifting=fickian, regularisation=shift); Sun et al. 2017's
    # CFL Ma (2h)^2 is 4 at CFL = dt Cs / h; 16 holds Taylor-Green's decay within 0.5 % at dt = 0.25 h / Cs
    shift_coef: float = 16.0
    # regularisation=shift: "taylor" corrects a shifted particle's density and velocity to first order along
    # the shift (renormalised gradients), "none" leaves them with the particle (docs/numerics.md)
    shift_correction: str = "none"
    # regularisation=shift at the kernel's scale: "removed" subtracts the shift's Shepard average, so the particles
    # are ordered without the smooth drift that the plain shift ("kept") moves fluid with (docs/numerics.md)
    shift_mean: str = "kept"
    # regularisation=shift next to a wall: "free" keeps the shift's normal component (the wall particles fill the
    # support), "no_inward" drops it where it points into the wall: that left a gap at the body and cut the viscous
    # drag by 13 % at D/dx 10 on the channel (docs/numerics.md)
    shift_wall: str = "free"
    # fluid lattice points are kept where r >= R + surface_clearance dx (sphstudy.scene).  With 0 (the
    # removed area equals the body's) some points start almost on the surface, 0.5 dx from the outer ring:
    # 8 points within 0.01 dx of it at D/dx 45, where Takeda and incompressible ended on the density bound
    # at t* 3.0 and 3.5, the worst particles being those points pushed 0.35 dx into the body
    surface_clearance: float = 0.0
    # how the fluid starts around the body: "lattice" (the square lattice up to the surface, less the points
    # inside it), "rings" (body_layers rings concentric with the body's, then the lattice; sphstudy.scene) or
    # "relaxed" (the lattice packed against the body before the run; sphstudy.solver.packing):
    # with the lattice the points next to the surface fall differently at each D/dx (docs/channel.md)
    fluid_start: str = "lattice"
    # fluid_start=relaxed: the lattice, then at most relax_sweeps packing sweeps of the fluid within relax_radius D
    # of the body's surface, the rest of the fluid held still (sphstudy.solver.packing)
    relax_sweeps: int = 3000
    relax_radius: float = 1.0
    # how a sample of the force history is taken: "interval_mean" averages the force over the steps since
    # the last sample (weighted by dt); "instant" takes the force of the last step.  The
    # force oscillates with the inflow's column period dx/U, and at D/dx 20 that period equals
    # sample_every (0.05 t*), so instant samples saw one phase only: Cd 2.167 against 1.908 for the
    # time average over t* 4-8 (Morris, Re 60).  D/dx 10, 40, 60 and 80 alias the same way.
    force_sampling: str = "interval_mean"
    sample_every: float = 0.05  # t* between two samples of the force history
    # delta-SPH diffusion coefficient (density=delta): D_a += delta h Cs sum_b psi_ab . grad W_ab V_b
    # (Molteni & Colagrossi 2009; 0.1 is the value of Antuono et al. 2010 and Fourtakas et al. 2019)
    delta_coef: float = 0.1
    # delta-SPH form: "molteni" (Molteni & Colagrossi 2009), or "antuono", its renormalised form (Antuono et al.
    # 2010), which vanishes for a linear density field (integrator=kdk or kdk_one_search)
    delta_form: str = "molteni"
    # t* over which start=ramp brings the inflow from 0 to U
    ramp_time: float = 1.0
    # the kernel gradient of the pressure and viscous terms: "none" is the plain grad W; "all" the renormalised
    # gradient of Bonet & Lok (1999) on every fluid particle (sphstudy.solver.correction; docs/numerics.md)
    kernel_correction: str = "none"
    # regularisation=tvf: the background pressure p_b that drives the transport velocity, in rho0 Cs^2; 16 keeps
    # Taylor-Green within 1 %, Adami et al. 2013's 1 decays 1.4-1.9x too fast here, 32 overshoots (docs/numerics.md)
    tvf_pb: float = 16.0
    # a push that breaks the wake's symmetry so that a run which must shed gets there: in the stream
    # a uniform body force makes the fluid's cross-stream velocity perturb_amplitude U sin^2(pi s),
    # s = (t* - perturb_start) / perturb_time, and returns it to rest (scene=channel: the body's surface
    # turns counter-clockwise at that speed, sphstudy.channel.ChannelScene); 0 (the default) is no push
    perturb_amplitude: float = 0.0
    perturb_start: float = 2.0  # t* at which the push begins (after the ramp of start=ramp)
    perturb_time: float = 2.0  # t* the push lasts: about a quarter of a shedding period at Re 60
    # open_boundary=characteristic: the outlet's incoming characteristic relaxes toward P0 at the rate
    # K = sigma Cs (1 - M^2) / L (Poinsot & Lele 1992; Rudy & Strikwerda 1980 recommend sigma ~ 0.27)
    outlet_sigma: float = 0.25
    # open_boundary=characteristic: what a buffer particle keeps when the buffer sets its density from the
    # pressure: "fixed" keeps its mass, so its volume m / rho departs from the spacing it has; "volume" keeps
    # its volume (dx^2 on the inlet's lattice, its own at the outlet) and its mass follows m = rho V
    buffer_mass: str = "fixed"
    # storage of the particle arrays on backend=cuda: "float32" halves the memory traffic of the step (the
    # arithmetic stays float64 in registers); on numba, of the fields the pair walks read (slower there)
    precision: str = "float64"
    # the hash of a finished run of the same flow under the same output root whose last fields start this run, at
    # its last t* (sphstudy.warmstart: a fine run from a coarse one's flow); "" starts from rest
    start_from: str = ""
    checkpoint_every_s: float = 60.0  # wall seconds between two checkpoints
    snapshot_times: list = field(default_factory=list)  # t* at which to keep a field snapshot
    final_snapshot: bool = True  # keep the fields at the end of the run (paper Fig. 12)


@dataclass
class Steady:
    """When a run may stop before t_end: the answer is known (paper Section 4.2, Cd(t) plateaus)."""

    enabled: bool = True
    t_min: float = 10.0  # the windows compared start after this t* (so no stop before t_min + 3 window)
    window: float = 4.0  # t* window of the running mean of Cd
    tol: float = 0.005  # relative change of the running mean between two windows
    periods: int = 4  # where the lift oscillates: average Cd over this many whole shedding periods
    # no stop while the lift amplitude grows: the amplitude of the smoothed Cl over the last window may be at
    # most this factor times that of the window before (a wake still on its way to shedding is not steady)
    lift_growth: float = 1.1
    cl_threshold: float = 0.02  # Cl amplitude above which the wake counts as shedding
    smooth: float = 1.0  # t* width of the running mean applied to Cl before looking for shedding
    # the highest St counted as vortex shedding: a lift period shorter than 1 / st_max is not the wake's (the
    # 8 D box's acoustic modes put regular lift oscillations at St 1.3-2.5 through the 1 t* running mean)
    st_max: float = 1.0
    # with probes: the mean rule also waits for the means of dp_probes (p_probe0 - p_probe1) over its three
    # windows to agree within tol (relative to max(|dp|, rho0 U^2)); the channel's Re 20 benchmark uses it
    dp_probes: bool = False


@dataclass
class Limits:
    """Bounds past which a run is declared unstable (the reason and t* are recorded)."""

    max_density_error: float = 0.2  # max |rho - rho0| / rho0 over fluid particles
    penetration: float = 0.5  # fluid deeper than this many dx inside the cylinder surface
    # clumping: more than clump_fraction of the fluid particles have a fluid neighbour closer than
    # clump_distance dx.  A single close pair is not enough: single pairs at 0.07 dx came and went in
    # otherwise smooth runs (D/dx 12, Re 60), while tensile instability clumps many particles at once.
    clump_distance: float = 0.25
    clump_fraction: float = 0.01
    dt_collapse: float = 1e-3  # dt below this fraction of the first step's dt


#: the scenes a run can use (sphstudy.run.SCENES): the paper's laterally periodic stream, or a walled channel
SCENES = ("stream", "channel")

#: inflow profiles of the channel (sphstudy.solver.boundaries.PROFILES)
INFLOW_PROFILES = ("parabolic", "uniform")


@dataclass
class Channel:
    """The walled channel of ``scene=channel``, lengths in D: no-slip walls (the ``wall`` slot) at y = 0 and
    y = height, inflow and outflow buffers (the ``open_boundary`` slot) beyond x = 0 and x = length.  The
    defaults are the geometry of the benchmark of Schaefer & Turek (1996): 22 D x 4.1 D, the cylinder 0.05 D
    below the centre line."""

    length: float = 22.0  # fluid length between the inflow and the outflow threshold
    height: float = 4.1  # between the walls
    x: float = 2.0  # cylinder centre, downstream of the inflow threshold
    y: float = 2.0  # cylinder centre, above the bottom wall
    # the inflow's profile; its mean is U, on which Re, Cd and Cl are defined (parabolic: maximum 1.5 U)
    profile: str = "parabolic"
    cylinder: bool = True  # false: the channel alone (plane Poiseuille flow)


@dataclass
class Refinement:
    """Nested regions of finer particles around the body and over its near wake (sphstudy.solver.refinement), lengths
    in D from the cylinder centre.  Each level outward doubles the spacing: ``resolution`` stays the D/dx at the
    body, the far field and the buffers are at resolution / 2^(levels - 1)."""

    levels: int = 1  # 1: one spacing everywhere
    radius: float = 1.25  # the finest level's circle around the body: the boundary layer and its separation
    wake_length: float = 2.0  # the finest level's box over the near wake, from the centre downstream
    wake_width: float = 1.5  # that box's height, centred on the body
    # each coarser level's circle and box reach this much further on every side: the layer in which a level's
    # particles meet the next one's (a coarse kernel support at D/dx 30 and 2 levels: 0.22 D)
    growth: float = 0.75
    # steps between two summation densities of the settled coarse particles (0: never): it holds the coarse
    # lattice's kernel sum at 1, but the resets make the force 4-15 times noisier (docs/numerics.md)
    reinit_every: int = 0


@dataclass
class RunConfig:
    """The public parameters of one cylinder run (paper Section 4)."""

    kernel: str = "quintic"
    viscosity: str = "morris"
    eos: str = "background"
    alpha: float = 1.1  # h / dx
    beta: float = 0.07  # P0 / (Cs^2 rho0)
    lam: float = 10.0  # Cs / U
    domain: str = "square"
    side: float = 8.0  # domain length L in D
    shift: float = 0.0  # upstream shift of the cylinder in D
    resolution: int = 12  # D / dx
    re: float = 20.0
    t_end: float = 30.0  # in t* = t U / D
    backend: str = "numba"
    scene: str = "stream"  # SCENES; domain, side and shift belong to the stream, channel.* to the channel
    # points [x, y] in D from the cylinder centre where pressure and velocity are recorded (sphstudy.observers)
    probes: list = field(default_factory=list)
    # the scheme's pieces (sphstudy.registry.SCHEME_SLOTS; bundles in sphstudy.schemes): "paper" is the
    # paper's method; scheme=modern sets all five, and each stays overridable
    wall: str = "paper"
    open_boundary: str = "paper"
    density: str = "paper"
    integrator: str = "paper"
    start: str = "impulsive"
    regularisation: str = "none"
    numerics: Numerics = field(default_factory=Numerics)
    steady: Steady = field(default_factory=Steady)
    limits: Limits = field(default_factory=Limits)
    channel: Channel = field(default_factory=Channel)
    refinement: Refinement = field(default_factory=Refinement)


#: the parameters a study sweeps; they become coordinates of the study dataset
SWEPT = ("kernel", "viscosity", "eos", "alpha", "beta", "lam", "domain", "side", "shift", "resolution", "re",
         *SCHEME_SLOTS, "scene")
