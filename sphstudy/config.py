"""Run configuration: the public parameters, their validation, and every derived value.

``RunConfig`` is the schema of the top-level keys a user sets (``kernel=quintic re=60`` ...).
``validate`` rejects bad input before any compute, naming the parameter, the value and what is
allowed.  ``derive`` turns a valid config into a frozen ``Case`` holding every physical and
numerical value of the run, computed in this one place (nondimensional units D = U = rho0 = 1).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

from .registry import EOS, KERNELS, SCHEME_SLOTS, VISCOSITIES
from .solver.filters import BODY_DENSITY, FILTERS
from .solver.kernels import SUPPORT
from .solver.shifting import SHIFTS

DOMAINS = ("square", "rectangle")
BACKENDS = ("numba",)
OUTFLOW_DENSITY = ("frozen", "rho0")


class ConfigError(ValueError):
    """A configuration value that is not allowed: names the parameter, the value and the rule."""

    def __init__(self, parameter: str, value, allowed: str):
        self.parameter, self.value, self.allowed = parameter, value, allowed
        super().__init__(f"{parameter}={value!r} is not allowed: {allowed}")


#: forms of the delta-SPH term (Numerics.delta_form)
DELTA_FORMS = ("molteni", "antuono")

#: how the force history is sampled (Numerics.force_sampling)
FORCE_SAMPLING = ("interval_mean", "instant")


@dataclass
class Numerics:
    """Numerical choices the paper leaves open (DESIGN.md), each a parameter."""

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
    shift_coef: float = 16.0
    # fluid lattice points are kept where r >= R + surface_clearance dx (sphstudy.scene).  With 0 (the
    # removed area equals the body's) some points start almost on the surface, 0.5 dx from the outer ring:
    # 8 points within 0.01 dx of it at D/dx 45, where Takeda and incompressible ended on the density bound
    # at t* 3.0 and 3.5, the worst particles being those points pushed 0.35 dx into the body
    surface_clearance: float = 0.0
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
    # 2010), which vanishes for a linear density field (integrator=kdk only)
    delta_form: str = "molteni"
    # t* over which start=ramp brings the inflow from 0 to U
    ramp_time: float = 1.0
    # open_boundary=characteristic: the outlet's incoming characteristic relaxes toward P0 at the rate
    # K = sigma Cs (1 - M^2) / L (Poinsot & Lele 1992; Rudy & Strikwerda 1980 recommend sigma ~ 0.27)
    outlet_sigma: float = 0.25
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
    # the scheme's pieces (sphstudy.registry.SCHEME_SLOTS; bundles in sphstudy.schemes): "paper" is the
    # paper's method; scheme=modern sets all five, and each stays overridable
    wall: str = "paper"
    open_boundary: str = "paper"
    density: str = "paper"
    integrator: str = "paper"
    start: str = "impulsive"
    numerics: Numerics = field(default_factory=Numerics)
    steady: Steady = field(default_factory=Steady)
    limits: Limits = field(default_factory=Limits)


#: the parameters a study sweeps; they become coordinates of the study dataset
SWEPT = ("kernel", "viscosity", "eos", "alpha", "beta", "lam", "domain", "side", "shift", "resolution", "re",
         *SCHEME_SLOTS)


@dataclass(frozen=True)
class Case:
    """Every value of one run, derived from a RunConfig by ``derive`` (units: D = U = rho0 = 1)."""

    config: dict
    kernel: str
    viscosity: str
    eos: str
    diameter: float
    velocity: float
    rho0: float
    re: float
    nu: float
    mu: float
    cs: float
    mach: float
    p0: float
    dx: float
    h: float
    support: float
    particle_mass: float
    length: float
    width: float
    nx: int
    ny: int
    buffer_layers: int
    buffer_width: float
    body_layers: int
    center: tuple
    radius: float
    dt_cfl: float
    dt_viscous: float
    dt_expected: float
    dt_criterion: float | str
    neighbours: float
    t_end: float
    numerics: dict
    steady: dict
    limits: dict

    def derived(self) -> dict:
        """The derived scalars, flat (for file attributes and logs)."""
        skip = {"config", "numerics", "steady", "limits"}
        out = {}
        for f in fields(self):
            if f.name in skip:
                continue
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


def _as_plain(cfg) -> dict:
    """A RunConfig, a dict, or an OmegaConf DictConfig, as a plain nested dict."""
    if isinstance(cfg, RunConfig):
        return asdict(cfg)
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    return dict(cfg)


def _number(params: dict, key: str, kind=float):
    value = params[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(key, value, f"must be a number ({kind.__name__})")
    if kind is int and float(value) != int(value):
        raise ConfigError(key, value, "must be a whole number")
    if not math.isfinite(float(value)):
        raise ConfigError(key, value, "must be finite")
    return kind(value)


#: ranges of the nested numerical parameters: (type, lower bound, lower bound excluded, upper bound or None)
_RANGES = {
    "numerics": {
        "euler_period": (int, 1, False, None), "beta_max": (float, 1.0, False, None),
        "c_cfl": (float, 0.0, True, 1.0), "c_visc": (float, 0.0, True, 1.0), "c_force": (float, 0.0, True, 1.0),
        "density_filter_period": (int, 1, False, None), "sample_every": (float, 0.0, True, None),
        "checkpoint_every_s": (float, 0.0, True, None), "shift_coef": (float, 0.0, False, None),
        "surface_clearance": (float, 0.0, False, 1.0), "delta_coef": (float, 0.0, False, 1.0),
        "ramp_time": (float, 0.0, True, None), "outlet_sigma": (float, 0.0, False, None),
    },
    "steady": {
        "t_min": (float, 0.0, False, None), "window": (float, 0.0, True, None), "tol": (float, 0.0, True, 1.0),
        "periods": (int, 1, False, None), "cl_threshold": (float, 0.0, False, None),
        "smooth": (float, 0.0, False, None), "lift_growth": (float, 1.0, False, None),
    },
    "limits": {
        "max_density_error": (float, 0.0, True, None), "penetration": (float, 0.0, True, None),
        "clump_distance": (float, 0.0, True, 1.0), "clump_fraction": (float, 0.0, True, 1.0),
        "dt_collapse": (float, 0.0, True, 1.0),
    },
}


def _check_range(section: dict, sub: str, key: str, kind, lo, lo_open: bool, hi) -> None:
    name = f"{sub}.{key}"
    try:
        value = _number(section, key, kind)
    except ConfigError as err:
        raise ConfigError(name, err.value, err.allowed) from None
    bad_lo = value <= lo if lo_open else value < lo
    if bad_lo or (hi is not None and value > hi):
        rule = f"{'>' if lo_open else '>='} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
        raise ConfigError(name, value, f"must be {rule}")


def validate(cfg) -> dict:
    """Check every public parameter; return the plain config dict or raise ConfigError."""
    params = _as_plain(cfg)
    defaults = asdict(RunConfig())
    unknown = set(params) - set(defaults) - {"hydra"}
    if unknown:
        key = sorted(unknown)[0]
        raise ConfigError(key, params[key], f"unknown parameter; allowed: {', '.join(defaults)}")
    merged = {**defaults, **{k: v for k, v in params.items() if k in defaults}}
    for sub in ("numerics", "steady", "limits"):
        merged[sub] = {**defaults[sub], **(params.get(sub) or {})}
    for key, reg in (("kernel", KERNELS), ("viscosity", VISCOSITIES), ("eos", EOS)):
        if merged[key] not in reg.names:
            raise ConfigError(key, merged[key], f"one of {', '.join(reg.names)}")
    for key, reg in SCHEME_SLOTS.items():
        if merged[key] not in reg.names:
            raise ConfigError(key, merged[key], f"one of {', '.join(reg.names)}")
    if merged["wall"] == "adami" and merged["numerics"].get("body_density", "continuity") != "continuity":
        raise ConfigError("numerics.body_density", merged["numerics"]["body_density"],
                          "applies to wall=paper only (wall=adami sets the wall density from the fluid); "
                          "use continuity")
    delta_form = merged["numerics"].get("delta_form", "molteni")
    if delta_form not in DELTA_FORMS:
        raise ConfigError("numerics.delta_form", delta_form, f"one of {', '.join(DELTA_FORMS)}")
    if delta_form == "antuono" and merged["integrator"] != "kdk":
        raise ConfigError("numerics.delta_form", delta_form, "antuono takes its gradients from the density pass of "
                          "integrator=kdk; use molteni with integrator=paper")
    if merged["domain"] not in DOMAINS:
        raise ConfigError("domain", merged["domain"], f"one of {', '.join(DOMAINS)}")
    if merged["backend"] not in BACKENDS:
        raise ConfigError("backend", merged["backend"], f"one of {', '.join(BACKENDS)}")
    alpha = _number(merged, "alpha")
    if alpha <= 0:
        raise ConfigError("alpha", alpha, "h/dx must be > 0")
    if _number(merged, "beta") < 0:
        raise ConfigError("beta", merged["beta"], "P0/(Cs^2 rho0) must be >= 0")
    if _number(merged, "lam") < 1:
        raise ConfigError("lam", merged["lam"], "Cs/U must be >= 1 (the paper uses 5-20)")
    if _number(merged, "re") <= 0:
        raise ConfigError("re", merged["re"], "the Reynolds number must be > 0")
    if _number(merged, "t_end") <= 0:
        raise ConfigError("t_end", merged["t_end"], "t* at the end must be > 0")
    side = _number(merged, "side")
    shift = _number(merged, "shift")
    resolution = _number(merged, "resolution", int)
    support_over_dx = float(SUPPORT[KERNELS.code(merged["kernel"])]) * alpha
    if resolution < math.ceil(support_over_dx):
        raise ConfigError(
            "resolution", resolution,
            f"D/dx must be at least the kernel support in spacings, {math.ceil(support_over_dx)} for "
            f"kernel={merged['kernel']} alpha={alpha} (a body narrower than the support is not resolved)",
        )
    if side <= 0:
        raise ConfigError("side", side, "the domain length in D must be > 0")
    buffer_layers = math.ceil(support_over_dx - 1e-9)
    dx = 1.0 / resolution
    length = side
    width = side if merged["domain"] == "square" else side / 2.0
    buffer_w = buffer_layers * dx
    margin = support_over_dx * dx
    need_len = 2 * buffer_w + 2 * margin + 1.0
    if length + 1e-12 < need_len:
        raise ConfigError(
            "side", side,
            f"domain too small: it must hold the cylinder, one kernel support of fluid on each side and both "
            f"buffers ({buffer_layers} layers each): length >= {need_len:.3f} D",
        )
    if width + 1e-12 < 1.0 + 2 * margin:
        raise ConfigError("side", side, f"domain too narrow for the cylinder and its lateral images: width >= "
                          f"{1.0 + 2 * margin:.3f} D")
    xc = length / 2.0 - shift
    lo, hi = xc - 0.5 - margin, xc + 0.5 + margin
    if lo < buffer_w - 1e-12 or hi > length - buffer_w + 1e-12:
        allowed = (length / 2.0 - buffer_w - 0.5 - margin)
        raise ConfigError("shift", shift, f"puts the cylinder (with one kernel support of fluid) into a buffer; "
                          f"|shift| <= {allowed:.3f} D for this domain")
    numerics = merged["numerics"]
    if numerics["density_filter"] not in FILTERS:
        raise ConfigError("numerics.density_filter", numerics["density_filter"], f"one of {', '.join(FILTERS)}")
    if numerics["body_density"] not in BODY_DENSITY:
        raise ConfigError("numerics.body_density", numerics["body_density"], f"one of {', '.join(BODY_DENSITY)}")
    if numerics["shifting"] not in SHIFTS:
        raise ConfigError("numerics.shifting", numerics["shifting"], f"one of {', '.join(SHIFTS)}")
    if numerics["force_sampling"] not in FORCE_SAMPLING:
        raise ConfigError("numerics.force_sampling", numerics["force_sampling"], f"one of {', '.join(FORCE_SAMPLING)}")
    if numerics["outflow_density"] not in OUTFLOW_DENSITY:
        raise ConfigError("numerics.outflow_density", numerics["outflow_density"],
                          f"one of {', '.join(OUTFLOW_DENSITY)}")
    for sub in ("numerics", "steady", "limits"):
        extra = sorted(set(merged[sub]) - set(defaults[sub]))
        if extra:
            raise ConfigError(f"{sub}.{extra[0]}", merged[sub][extra[0]],
                              f"unknown parameter; allowed: {', '.join(defaults[sub])}")
        for key, (kind, lo, lo_open, hi) in _RANGES[sub].items():
            _check_range(merged[sub], sub, key, kind, lo, lo_open, hi)
    for sub, key in (("numerics", "final_snapshot"), ("steady", "enabled")):
        if not isinstance(merged[sub][key], bool):
            raise ConfigError(f"{sub}.{key}", merged[sub][key], "must be true or false")
    times = numerics["snapshot_times"]
    if not isinstance(times, list | tuple) or any(
            isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0 for t in times):
        raise ConfigError("numerics.snapshot_times", times, "a list of t* values >= 0")
    merged["resolution"] = resolution
    for key in ("alpha", "beta", "lam", "side", "shift", "re", "t_end"):
        merged[key] = float(merged[key])
    return merged


def derive(cfg) -> Case:
    """Derive every value of a run from its config (after ``validate``), in one place.

    nu = U D / Re; Cs = lam U; P0 = beta Cs^2 rho0 (paper Section 4.2; 'beta Cs rho0' of Section
    4.2.4 is dimensionally wrong); h = alpha dx; m = rho0 dx^2; time steps from paper Eqs. (14)-(15).
    """
    p = validate(cfg)
    diameter = velocity = rho0 = 1.0
    dx = diameter / p["resolution"]
    h = p["alpha"] * dx
    support = float(SUPPORT[KERNELS.code(p["kernel"])]) * h
    nu = velocity * diameter / p["re"]
    cs = p["lam"] * velocity
    p0 = p["beta"] * cs * cs * rho0 if p["eos"] == "background" else 0.0
    length = p["side"] * diameter
    width = length if p["domain"] == "square" else length / 2.0
    nx = max(int(round(length / dx)), 1)
    ny = max(int(round(width / dx)), 1)
    buffer_layers = math.ceil(support / dx - 1e-9)
    num = p["numerics"]
    dt_cfl = num["c_cfl"] * h / cs
    dt_visc = num["c_visc"] * h * h / nu
    radius = diameter / 2.0
    return Case(
        config=p,
        kernel=p["kernel"], viscosity=p["viscosity"], eos=p["eos"],
        diameter=diameter, velocity=velocity, rho0=rho0, re=velocity * diameter / nu, nu=nu, mu=rho0 * nu,
        cs=cs, mach=velocity / cs, p0=p0, dx=dx, h=h, support=support, particle_mass=rho0 * dx * dx,
        length=nx * dx, width=ny * dx, nx=nx, ny=ny,
        buffer_layers=buffer_layers, buffer_width=buffer_layers * dx,
        body_layers=min(buffer_layers, int(math.ceil(radius / dx))),
        center=(nx * dx / 2.0 - p["shift"] * diameter, ny * dx / 2.0), radius=radius,
        dt_cfl=dt_cfl, dt_viscous=dt_visc, dt_expected=min(dt_cfl, dt_visc),
        dt_criterion="cfl" if dt_cfl <= dt_visc else "viscous",
        neighbours=math.pi * (support / dx) ** 2,
        t_end=p["t_end"], numerics=dict(num), steady=dict(p["steady"]), limits=dict(p["limits"]),
    )
