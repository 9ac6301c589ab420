"""The numba solver's settings: the physical and numerical values a run needs, checked on construction."""
from __future__ import annotations

from dataclasses import dataclass

from .. import registry
from ..registry import DENSITIES, EOS, INTEGRATORS, KERNELS, REGULARISATIONS, VISCOSITIES, WALLS
from ..schema import Numerics
from .correction import KERNEL_CORRECTIONS
from .filters import BODY_DENSITY, FILTERS
from .kernels import SUPPORT
from .shifting import SHIFT_CORRECTIONS, SHIFT_MEANS, SHIFT_WALL_RULES, SHIFTS

#: the numerical defaults of a run (sphstudy.config.Numerics), the one source of them
_NUM = Numerics()

@dataclass(frozen=True)
class SolverSettings:
    """Physical and numerical values a run needs; names are the registries' public names.  The numerical
    defaults are those of a cylinder run (sphstudy.config.Numerics) and the scheme pieces default to the
    paper's (sphstudy.schemes)."""

    kernel: str
    viscosity: str
    eos: str
    h: float
    cs: float
    nu: float
    rho0: float = 1.0
    p0: float = 0.0
    beta_max: float = _NUM.beta_max
    euler_period: int = _NUM.euler_period
    c_cfl: float = _NUM.c_cfl
    c_visc: float = _NUM.c_visc
    c_force: float = _NUM.c_force
    body_accel: tuple[float, float] = (0.0, 0.0)
    dt_fixed: float = 0.0  # > 0: use this step instead of Eqs. (14)-(16)
    density_filter: str = _NUM.density_filter  # with density="paper" (sphstudy.solver.filters)
    density_filter_period: int = _NUM.density_filter_period
    body_density: str = _NUM.body_density  # or "fluid_average" (sphstudy.solver.filters.BODY_DENSITY)
    # particle shifting (sphstudy.solver.shifting), not in the paper: "fickian" shifts FLUID particles
    # every step by D = shift_coef h |u|max dt times the concentration gradient (Sun et al. 2017)
    shifting: str = _NUM.shifting
    shift_coef: float = _NUM.shift_coef
    shift_cap: float = 0.1  # largest shift per step, in units of h
    wall: str = "paper"  # sphstudy.registry.WALLS
    density: str = "paper"  # sphstudy.registry.DENSITIES: "delta" adds delta-SPH diffusion, no filter
    delta_coef: float = _NUM.delta_coef
    delta_form: str = _NUM.delta_form  # "molteni" or "antuono" (kick-drift-kick only; sphstudy.solver.numba.step)
    integrator: str = "paper"  # sphstudy.registry.INTEGRATORS
    # sphstudy.registry.REGULARISATIONS: "shift" (delta+-SPH) or "tvf" (transport velocity) in each step's drift
    regularisation: str = "none"
    tvf_pb: float = _NUM.tvf_pb  # regularisation=tvf: background pressure p_b in rho0 Cs^2 (solver.numba.transport)
    shift_correction: str = _NUM.shift_correction  # regularisation=shift: "taylor" carries rho and u along the shift
    shift_wall: str = _NUM.shift_wall  # regularisation=shift next to a wall (sphstudy.solver.shifting.SHIFT_WALL_RULES)
    shift_mean: str = _NUM.shift_mean  # regularisation=shift: "removed" subtracts its kernel average (SHIFT_MEANS)
    kernel_correction: str = _NUM.kernel_correction  # "all": Bonet-Lok gradients (sphstudy.solver.correction)
    # the neighbour search's cells are cell_support / CELL_REACH wide (0: the run's support); with refinement
    # twice the finest support, so that the far field's cells hold their particles (docs/numerics.md)
    cell_support: float = 0.0
    # the pair passes that keep no neighbour lists evaluate each pair once and add it to both particles: the same
    # sums in another order, and the faster walk (docs/numerics.md); False: the gather of each particle's pairs
    pairs_once: bool = True
    # storage of the cell-ordered fields the pair walks read (the particles' state and the arithmetic stay float64):
    # float32 halves their memory traffic, measured slower on the CPU (docs/numerics.md, "The compiled step")
    precision: str = "float64"

    def __post_init__(self):
        for slot, reg in (("kernel", KERNELS), ("viscosity", VISCOSITIES), ("eos", EOS), ("wall", WALLS),
                          ("density", DENSITIES), ("integrator", INTEGRATORS), ("regularisation", REGULARISATIONS)):
            reg.code(getattr(self, slot))
        if self.h <= 0 or self.cs <= 0 or self.nu < 0 or self.rho0 <= 0:
            raise ValueError(f"need h > 0, cs > 0, nu >= 0, rho0 > 0; got {self}")
        if self.euler_period < 1:
            raise ValueError(f"euler_period={self.euler_period} must be >= 1")
        for name, allowed in (("density_filter", FILTERS), ("body_density", BODY_DENSITY), ("shifting", SHIFTS),
                              ("shift_correction", SHIFT_CORRECTIONS), ("shift_wall", SHIFT_WALL_RULES),
                              ("shift_mean", SHIFT_MEANS),
                              ("kernel_correction", KERNEL_CORRECTIONS), ("precision", ("float64", "float32"))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}={getattr(self, name)!r} is not known; allowed: {', '.join(allowed)}")
        if self.shifting != "none" and self.regularisation != "none":
            raise ValueError(f"shifting={self.shifting!r} and regularisation={self.regularisation!r} both shift the "
                             "particles; use one")
        if self.shift_coef < 0 or self.shift_cap < 0 or self.tvf_pb < 0:
            raise ValueError(f"need shift_coef, shift_cap, tvf_pb >= 0; got {self.shift_coef}, {self.shift_cap}, "
                             f"{self.tvf_pb}")
        if self.shift_mean != "kept" and self.shift_correction != "none":
            raise ValueError(f"shift_mean={self.shift_mean!r} needs shift_correction='none'")
        if self.regularisation == "tvf" and self.integrator not in registry.KDK_INTEGRATORS:
            raise ValueError(f"regularisation='tvf' needs a kick-drift-kick integrator; got {self.integrator!r}")
        if self.density_filter_period < 1:
            raise ValueError(f"density_filter_period={self.density_filter_period} must be >= 1")
        if self.delta_coef < 0:
            raise ValueError(f"delta_coef={self.delta_coef} must be >= 0")

    @property
    def support(self) -> float:
        return float(SUPPORT[KERNELS.code(self.kernel)] * self.h)

    @property
    def mu(self) -> float:
        return self.rho0 * self.nu


def solver_settings(case) -> SolverSettings:
    """The solver's settings of a derived case (``sphstudy.config.Case``): physics from the case, numerics
    from its ``numerics`` section, the scheme pieces from their slots."""
    num = case.numerics
    return SolverSettings(
        kernel=case.kernel, viscosity=case.viscosity, eos=case.eos, h=case.h, cs=case.cs, nu=case.nu,
        rho0=case.rho0, p0=case.p0, beta_max=num["beta_max"], euler_period=int(num["euler_period"]),
        c_cfl=num["c_cfl"], c_visc=num["c_visc"], c_force=num["c_force"],
        density_filter=num["density_filter"], density_filter_period=int(num["density_filter_period"]),
        body_density=num["body_density"], shifting=num["shifting"], shift_coef=float(num["shift_coef"]),
        wall=case.config["wall"], density=case.config["density"], delta_coef=float(num["delta_coef"]),
        delta_form=num["delta_form"], integrator=case.config["integrator"],
        regularisation=case.config["regularisation"], shift_correction=num["shift_correction"],
        shift_wall=num["shift_wall"], kernel_correction=num["kernel_correction"], tvf_pb=float(num["tvf_pb"]),
        shift_mean=num["shift_mean"], cell_support=2.0 * case.support if _refined(case.config) else 0.0,
        precision=num.get("precision", "float64"),
    )


def _refined(config: dict) -> bool:
    return int(config.get("refinement", {}).get("levels", 1)) > 1
