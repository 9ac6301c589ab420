"""Run configuration checked and derived: ``validate`` and ``derive``.

``RunConfig`` (:mod:`sphstudy.schema`, re-exported here) is the schema of the top-level keys a user
sets (``kernel=quintic re=60`` ...).  ``validate`` rejects bad input before any compute, naming
the parameter, the value and what is allowed.  ``derive`` turns a valid config into a frozen
``Case`` holding every physical and numerical value of the run, computed in this one place
(nondimensional units D = U = rho0 = 1).
"""
from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, fields

from .cost import check_bounds, lattice
from .regions import check_refinement, coarsening
from .registry import CUDA_REFUSES, EOS, KDK_INTEGRATORS, KERNELS, SCHEME_SLOTS, VISCOSITIES  # noqa: F401 (re-exported)
from .schema import (
    DELTA_FORMS,
    FORCE_SAMPLING,
    INFLOW_PROFILES,
    SCENES,
    SWEPT,
    Channel,
    Limits,
    Numerics,
    RunConfig,
    Steady,
)
from .solver.correction import KERNEL_CORRECTIONS
from .solver.filters import BODY_DENSITY, FILTERS
from .solver.kernels import SUPPORT
from .solver.shifting import SHIFT_CORRECTIONS, SHIFT_MEANS, SHIFT_WALL_RULES, SHIFTS

DOMAINS = ("square", "rectangle")
BACKENDS = ("numba", "cuda")
OUTFLOW_DENSITY = ("frozen", "rho0")
BUFFER_MASS = ("fixed", "volume")
FLUID_STARTS = ("lattice", "rings", "relaxed")
PRECISIONS = ("float64", "float32")


class ConfigError(ValueError):
    """A configuration value that is not allowed: names the parameter, the value and the rule."""

    def __init__(self, parameter: str, value, allowed: str):
        self.parameter, self.value, self.allowed = parameter, value, allowed
        super().__init__(f"{parameter}={value!r} is not allowed: {allowed}")


__all__ = ["DELTA_FORMS", "FORCE_SAMPLING", "INFLOW_PROFILES", "SCENES", "SWEPT", "Case", "Channel", "ConfigError",
           "Limits", "Numerics", "RunConfig", "Steady", "derive", "validate"]

#: the nested sections of a config
SECTIONS = ("numerics", "steady", "limits", "channel", "refinement")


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
        "relax_sweeps": (int, 1, False, None), "relax_radius": (float, 0.0, True, None),
        "perturb_amplitude": (float, 0.0, False, 1.0), "perturb_start": (float, 0.0, False, None),
        "perturb_time": (float, 0.0, True, None), "tvf_pb": (float, 0.0, False, None),
    },
    "steady": {
        "t_min": (float, 0.0, False, None), "window": (float, 0.0, True, None), "tol": (float, 0.0, True, 1.0),
        "periods": (int, 1, False, None), "cl_threshold": (float, 0.0, False, None),
        "smooth": (float, 0.0, False, None), "lift_growth": (float, 1.0, False, None),
        "st_max": (float, 0.0, True, None),
    },
    "limits": {
        "max_density_error": (float, 0.0, True, None), "penetration": (float, 0.0, True, None),
        "clump_distance": (float, 0.0, True, 1.0), "clump_fraction": (float, 0.0, True, 1.0),
        "dt_collapse": (float, 0.0, True, 1.0),
    },
    "channel": {
        "length": (float, 0.0, True, None), "height": (float, 0.0, True, None),
        "x": (float, 0.0, False, None), "y": (float, 0.0, False, None),
    },
    "refinement": {},  # sphstudy.regions.check_refinement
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


def _check_stream(merged: dict, side: float, shift: float, resolution: int, buffer_layers: int, margin: float):
    """The stream's domain holds the cylinder, one kernel support of fluid around it and both buffers."""
    if side <= 0:
        raise ConfigError("side", side, "the domain length in D must be > 0")
    dx = 1.0 / resolution
    length = side
    width = side if merged["domain"] == "square" else side / 2.0
    buffer_w = buffer_layers * dx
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


def _check_channel(channel: dict, margin: float) -> None:
    """The channel holds the cylinder with one kernel support of fluid between it and each wall and buffer."""
    for key in ("length", "height"):
        _check_range(channel, "channel", key, float, 0.0, True, None)
    for key in ("x", "y"):
        _check_range(channel, "channel", key, float, 0.0, False, None)
    if not isinstance(channel["cylinder"], bool):
        raise ConfigError("channel.cylinder", channel["cylinder"], "must be true or false")
    if channel["profile"] not in INFLOW_PROFILES:
        raise ConfigError("channel.profile", channel["profile"], f"one of {', '.join(INFLOW_PROFILES)}")
    length, height = float(channel["length"]), float(channel["height"])
    if height < 4 * margin or length < 4 * margin:
        raise ConfigError("channel.height" if height < 4 * margin else "channel.length",
                          height if height < 4 * margin else length,
                          f"must be at least four kernel supports ({4 * margin:.3f} D)")
    if not channel["cylinder"]:
        return
    reach = 0.5 + margin
    for key, size, what in (("x", length, "the inflow and outflow thresholds"), ("y", height, "the walls")):
        value = float(channel[key])
        if value < reach - 1e-12 or value > size - reach + 1e-12:
            raise ConfigError(f"channel.{key}", value,
                              f"puts the cylinder (radius 0.5 D, with one kernel support of fluid, {margin:.3f} D) "
                              f"into {what}: {reach:.3f} <= {key} <= {size - reach:.3f}")


def _check_probes(probes) -> None:
    """Probes are a list of [x, y] points with finite coordinates."""
    if not isinstance(probes, list | tuple):
        raise ConfigError("probes", probes, "a list of [x, y] points in D from the cylinder centre")
    for point in probes:
        if (not isinstance(point, list | tuple) or len(point) != 2
                or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) for v in point)):
            raise ConfigError("probes", probes, f"a list of [x, y] points in D from the cylinder centre; {point!r} "
                              "is not one")


def validate(cfg) -> dict:
    """Check every public parameter; return the plain config dict or raise ConfigError."""
    params = _as_plain(cfg)
    defaults = asdict(RunConfig())
    unknown = set(params) - set(defaults) - {"hydra"}
    if unknown:
        key = sorted(unknown)[0]
        raise ConfigError(key, params[key], f"unknown parameter; allowed: {', '.join(defaults)}")
    merged = {**defaults, **{k: v for k, v in params.items() if k in defaults}}
    for sub in SECTIONS:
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
    if delta_form == "antuono" and merged["integrator"] not in KDK_INTEGRATORS:
        raise ConfigError("numerics.delta_form", delta_form, "antuono takes its gradients from the density pass of "
                          "integrator=kdk or kdk_one_search; use molteni with integrator=paper")
    if merged["domain"] not in DOMAINS:
        raise ConfigError("domain", merged["domain"], f"one of {', '.join(DOMAINS)}")
    if merged["backend"] not in BACKENDS:
        raise ConfigError("backend", merged["backend"], f"one of {', '.join(BACKENDS)}")
    if merged["backend"] == "cuda":
        for key, refused in CUDA_REFUSES.items():
            if merged["numerics"].get(key) in refused:
                raise ConfigError(f"numerics.{key}", merged["numerics"][key],
                                  "is not available with backend=cuda (the device step does not have it); "
                                  f"use {defaults['numerics'][key]}, or backend=numba")
        if merged["integrator"] == "kdk_one_search":
            raise ConfigError("integrator", merged["integrator"], "is not available with backend=cuda (the device "
                              "step searches once per sum); use kdk or paper, or backend=numba")
        if merged["regularisation"] in CUDA_REFUSES["regularisation"]:
            raise ConfigError("regularisation", merged["regularisation"], "is not available with backend=cuda (the "
                              "device step has no transport velocity); use shift or none, or backend=numba")
    if merged["regularisation"] == "tvf" and merged["integrator"] not in KDK_INTEGRATORS:
        raise ConfigError("regularisation", merged["regularisation"], "advects with the transport velocity over a "
                          f"kick-drift-kick step; integrator={merged['integrator']} is not one: use integrator=kdk")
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
    if merged["scene"] not in SCENES:
        raise ConfigError("scene", merged["scene"], f"one of {', '.join(SCENES)}")
    buffer_layers = math.ceil(support_over_dx - 1e-9)
    margin = support_over_dx / resolution
    if merged["scene"] == "stream":
        _check_stream(merged, side, shift, resolution, buffer_layers, margin)
    else:
        _check_channel(merged["channel"], margin)
    _check_probes(merged["probes"])
    check_bounds({**merged, "resolution": resolution, "side": side, "t_end": float(merged["t_end"])},
                 support_over_dx, ConfigError)
    numerics = merged["numerics"]
    for key, allowed in (("density_filter", FILTERS), ("body_density", BODY_DENSITY), ("shifting", SHIFTS),
                         ("force_sampling", FORCE_SAMPLING), ("precision", PRECISIONS),
                         ("outflow_density", OUTFLOW_DENSITY), ("buffer_mass", BUFFER_MASS),
                         ("fluid_start", FLUID_STARTS), ("shift_correction", SHIFT_CORRECTIONS),
                         ("shift_wall", SHIFT_WALL_RULES), ("kernel_correction", KERNEL_CORRECTIONS),
                         ("shift_mean", SHIFT_MEANS)):
        if numerics[key] not in allowed:
            raise ConfigError(f"numerics.{key}", numerics[key], f"one of {', '.join(allowed)}")
    if numerics["shifting"] != "none" and merged["regularisation"] != "none":
        raise ConfigError("numerics.shifting", numerics["shifting"], f"regularisation={merged['regularisation']} "
                          "shifts the particles already; use none (numerics.shifting is the paper scheme's option)")
    if numerics["shift_correction"] != "none" and merged["regularisation"] != "shift":
        raise ConfigError("numerics.shift_correction", numerics["shift_correction"],
                          "applies to regularisation=shift only; use none")
    if merged["regularisation"] != "shift":
        # the shift's option means nothing without the shift: the modern bundle's value must not refuse (or re-hash)
        # scheme=modern regularisation=none
        numerics["shift_mean"] = "kept"
    if numerics["shift_mean"] != "kept" and numerics["shift_correction"] != "none":
        raise ConfigError("numerics.shift_mean", numerics["shift_mean"],
                          "with shift_correction=taylor the correction follows the shift before its mean is removed; "
                          "use kept, or numerics.shift_correction=none")
    if numerics["buffer_mass"] != "fixed" and merged["open_boundary"] != "characteristic":
        raise ConfigError("numerics.buffer_mass", numerics["buffer_mass"],
                          f"open_boundary={merged['open_boundary']} sets no buffer density from the pressure; "
                          "'volume' needs open_boundary=characteristic")
    for sub in SECTIONS:
        extra = sorted(set(merged[sub]) - set(defaults[sub]))
        if extra:
            raise ConfigError(f"{sub}.{extra[0]}", merged[sub][extra[0]],
                              f"unknown parameter; allowed: {', '.join(defaults[sub])}")
        for key, (kind, lo, lo_open, hi) in _RANGES[sub].items():
            _check_range(merged[sub], sub, key, kind, lo, lo_open, hi)
    check_refinement(merged, resolution, buffer_layers, support_over_dx, ConfigError)
    if numerics["perturb_amplitude"] and merged["scene"] == "channel" and merged["backend"] != "numba":
        raise ConfigError("numerics.perturb_amplitude", numerics["perturb_amplitude"],
                          f"spins the channel's body on backend=numba only (backend={merged['backend']}); use 0, or "
                          "backend=numba")
    start = numerics["start_from"]
    if not isinstance(start, str) or (start and not re.fullmatch(r"[0-9a-f]{12}", start)):
        raise ConfigError("numerics.start_from", start, "'' (start from rest) or the 12-hex-digit hash of a finished "
                          "run (quote one of digits alone: numerics.start_from=\"'0123...'\")")
    if start and merged["backend"] != "numba":
        raise ConfigError("numerics.start_from", start, f"starts a run on backend=numba only "
                          f"(backend={merged['backend']}); use '' or backend=numba")
    for sub, key in (("numerics", "final_snapshot"), ("steady", "enabled"), ("steady", "dp_probes"),
                     ("channel", "cylinder")):
        if not isinstance(merged[sub][key], bool):
            raise ConfigError(f"{sub}.{key}", merged[sub][key], "must be true or false")
    times = numerics["snapshot_times"]
    if not isinstance(times, list | tuple) or any(
            isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0 for t in times):
        raise ConfigError("numerics.snapshot_times", times, "a list of t* values >= 0")
    merged["resolution"] = resolution
    for key in ("alpha", "beta", "lam", "side", "shift", "re", "t_end"):
        merged[key] = float(merged[key])
    for key in ("length", "height", "x", "y"):
        merged["channel"][key] = float(merged["channel"][key])
    merged["probes"] = [[float(v) for v in point] for point in merged["probes"]]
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
    buffer_layers = math.ceil(support / dx - 1e-9)
    nx, ny = lattice(p, buffer_layers)
    if p["scene"] == "channel":
        center = (buffer_layers * dx + p["channel"]["x"] * diameter, p["channel"]["y"] * diameter)
    else:
        center = (nx * dx / 2.0 - p["shift"] * diameter, ny * dx / 2.0)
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
        buffer_layers=buffer_layers, buffer_width=buffer_layers * dx * coarsening(p),
        body_layers=min(buffer_layers, int(math.ceil(radius / dx))),
        center=center, radius=radius,
        dt_cfl=dt_cfl, dt_viscous=dt_visc, dt_expected=min(dt_cfl, dt_visc),
        dt_criterion="cfl" if dt_cfl <= dt_visc else "viscous",
        neighbours=math.pi * (support / dx) ** 2,
        t_end=p["t_end"], numerics=dict(num), steady=dict(p["steady"]), limits=dict(p["limits"]),
    )
