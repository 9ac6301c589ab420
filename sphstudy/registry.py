"""Registries of the solver's physics slots.

Each slot maps a public configuration name (the value a user types, e.g. ``kernel=quintic``)
to the small integer code that the compiled step branches on.  This module is the single
source of the list of valid names: the Hydra config groups, the validation messages and the
solver all read it.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Registry:
    """An ordered name -> code table for one physics slot, with notes per entry."""

    slot: str
    entries: dict[str, int]
    notes: dict[str, str] = field(default_factory=dict)

    def code(self, name: str) -> int:
        """Return the integer code of ``name``, or raise a ValueError listing valid names."""
        try:
            return self.entries[name]
        except KeyError:
            raise ValueError(
                f"{self.slot}={name!r} is not known; allowed: {', '.join(self.names)}"
            ) from None

    def name(self, code: int) -> str:
        for key, value in self.entries.items():
            if value == code:
                return key
        raise ValueError(f"{self.slot} code {code} is not known")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.entries)


KERNELS = Registry(
    "kernel",
    {"quadratic": 0, "cubic": 1, "wendland": 2, "quintic": 3},
    {
        "quadratic": "Johnson et al. 1996, paper Eq. (10); constant second derivative",
        "cubic": "cubic B-spline, Monaghan 1988, paper Eq. (11)",
        "wendland": "Wendland C2, Wendland 1995, paper Eq. (12)",
        "quintic": "quintic spline, Schoenberg 1946 / Morris et al. 1997, paper Eq. (13), support 3h",
    },
)

EOS = Registry(
    "eos",
    {"ideal_gas": 0, "linear": 1, "background": 2},
    {
        "ideal_gas": "P = Cs^2 rho, paper Eq. (3)",
        "linear": "P = Cs^2 (rho - rho0), paper Eq. (4)",
        "background": "P = P0 + Cs^2 (rho - rho0), P0 = beta Cs^2 rho0, paper Eq. (5)",
    },
)

VISCOSITIES = Registry(
    "viscosity",
    {"morris": 0, "shao_lo": 1, "takeda": 2, "incompressible": 3},
    {
        "morris": "Morris et al. 1997, paper Eq. (6)",
        "shao_lo": "Shao and Lo 2003, paper Eq. (7)",
        "takeda": "Takeda et al. 1994, paper Eq. (8) with v_ba (sign misprint fixed)",
        "incompressible": "paper Eq. (9) with v_ba (sign misprint fixed)",
    },
)

#: Particle kinds, stored as int8 in the particle arrays.
FLUID, BOUNDARY, INFLOW, OUTFLOW, DEAD = 0, 1, 2, 3, 4
KIND_NAMES = {FLUID: "fluid", BOUNDARY: "boundary", INFLOW: "inflow", OUTFLOW: "outflow", DEAD: "dead"}

REGISTRIES = {"kernel": KERNELS, "eos": EOS, "viscosity": VISCOSITIES}

# -- scheme pieces: each a slot of its own, "paper" being the paper's method (sphstudy.schemes) -----------------
WALLS = Registry(
    "wall",
    {"paper": 0, "adami": 1},
    {
        "paper": "fixed particles with continuity density and the Morris et al. 1997 mirrored velocity "
                 "(beta cap), paper Section 2.4.1",
        "adami": "Adami, Hu & Adams 2012 (J. Comput. Phys. 231, 7057), Eqs. (22), (23), (27): wall pressure "
                 "extrapolated from the fluid, density from the inverse EOS, wall velocity 2 u_wall - u_fluid",
    },
)

OPEN_BOUNDARIES = Registry(
    "open_boundary",
    {"paper": 0, "characteristic": 1},
    {
        "paper": "inflow imposes u and rho0, outflow freezes every field (paper Section 2.4.2, Federico et al. 2012)",
        "characteristic": "inflow imposes u and extrapolates p; outflow extrapolates u and sets p through the "
                          "incoming characteristic relaxed toward P0 (Poinsot & Lele 1992; Lastiwka, Basa & "
                          "Quinlan 2009; Negi, Ramachandran & Haftu 2020)",
    },
)

DENSITIES = Registry(
    "density",
    {"paper": 0, "delta": 1},
    {
        "paper": "continuity, paper Eq. (1), with numerics.density_filter every density_filter_period steps",
        "delta": "continuity with delta-SPH diffusion every step, delta = numerics.delta_coef (Molteni & "
                 "Colagrossi 2009; Fourtakas et al. 2019 without gravity); no filter",
    },
)

INTEGRATORS = Registry(
    "integrator",
    {"paper": 0, "kdk": 1, "kdk_one_search": 2},
    {
        "paper": "modified Verlet with an Euler step every numerics.euler_period steps (Monaghan 1994), "
                 "CFL on Cs, paper Eqs. (14)-(16)",
        "kdk": "kick-drift-kick leapfrog, one right-hand side per step (symplectic; stable for viscous damping "
               "up to lambda dt = 4), CFL on Cs + |u|max",
        "kdk_one_search": "kick-drift-kick with the density rate at the end-of-step positions: the density and the "
                          "acceleration share one neighbour search per step (Stormer-Verlet in density and "
                          "velocity, as kdk); CFL on Cs + |u|max; backend=numba",
    },
)

#: the kick-drift-kick integrators, whose density pass gives the renormalised delta-SPH its gradients
KDK_INTEGRATORS = ("kdk", "kdk_one_search")

#: scheme options backend=cuda does not have: setting -> refused values (checked by sphstudy.config before any
#: compute and by sphstudy.solver.cuda.backend); the numerics keys among them are checked in the numerics section
CUDA_REFUSES = {"shifting": ("fickian",), "integrator": ("kdk_one_search",), "kernel_correction": ("all",),
                "regularisation": ("tvf",)}

STARTS = Registry(
    "start",
    {"impulsive": 0, "ramp": 1},
    {
        "impulsive": "fluid at U everywhere at t = 0 (paper Section 4)",
        "ramp": "fluid at rest; the inflow and a uniform body force bring it to U over numerics.ramp_time t*, "
                "U(t) = U (1 - cos(pi t / T)) / 2",
    },
)

REGULARISATIONS = Registry(
    "regularisation",
    {"none": 0, "shift": 1, "tvf": 2},
    {
        "none": "the particles move with the flow (paper Section 2)",
        "shift": "delta+-SPH particle shifting inside each step's drift (Sun, Colagrossi, Marrone & Zhang 2017), "
                 "the buffers as neighbours, no shift into a wall or a buffer; numerics.shift_coef, "
                 "numerics.shift_correction",
        "tvf": "transport-velocity formulation (Adami, Hu & Adams 2013): the particles advect with a velocity "
               "corrected by a background pressure, numerics.tvf_pb, and the momentum carries the extra stress; "
               "kick-drift-kick integrators only",
    },
)

#: the scheme slots, in the order a label lists them
SCHEME_SLOTS = {"wall": WALLS, "open_boundary": OPEN_BOUNDARIES, "density": DENSITIES, "integrator": INTEGRATORS,
                "start": STARTS, "regularisation": REGULARISATIONS}
