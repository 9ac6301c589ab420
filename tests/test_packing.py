"""The packed start (numerics.fluid_start=relaxed, sphstudy.solver.packing): it balances the fluid next to the
body, makes that arrangement the same at an odd and an even D/dx where the lattice's is not, moves nothing
outside its region, and its parameters are checked before any compute."""
import numpy as np
import pytest
from _start import nearest_to_rear

from sphstudy.channel import channel_layout
from sphstudy.config import ConfigError, derive
from sphstudy.registry import FLUID, KERNELS
from sphstudy.scene import relaxed_start
from sphstudy.solver.cells import build_cells, gather_sorted
from sphstudy.solver.numba.core import CELL_REACH, cell_grid
from sphstudy.solver.shifting import R_CLUMP, fickian_shift

SWEEPS = 1500


def packed(res: int, start: str = "relaxed", sweeps: int = SWEEPS):
    case = derive({"scene": "channel", "resolution": res, "alpha": 1.3,
                   "numerics": {"fluid_start": start, "relax_sweeps": sweeps}})
    layout = channel_layout(case)
    before = layout.particles.pos[: layout.particles.n].copy()
    info = relaxed_start(case, layout)
    return case, layout, before, info


def imbalance(case, layout) -> np.ndarray:
    """|sum_b grad_a W_ab V_b| h of every FLUID particle (zero for a particle in balance with its neighbours),
    from the shift kernel with D = 1 (the anti-clumping term included: packing balances that sum)."""
    p, box = layout.particles, layout.box
    length = np.asarray(box.length, float)
    ncell = cell_grid(length, box.periodic, case.support)
    order, start, cell, _ = build_cells(p.pos, p.kind, p.n, np.asarray(box.lo, float), ncell, length / ncell)
    fields, skind, _ = gather_sorted(order, p.pos, p.vel, np.full(p.rho.shape, case.rho0), p.mass, p.kind, p.normal,
                                     p.depth, 0, case.rho0, 1.0, 0.0)
    out = np.zeros_like(p.pos)
    fickian_shift(fields, skind, start, cell, ncell, CELL_REACH, np.asarray(box.periodic, np.bool_), length,
                  KERNELS.code(case.kernel), case.h, case.support, order, 1.0, R_CLUMP, case.rho0, 1e30, out)
    return np.hypot(*out[: p.n].T) * case.h


def near_surface(case, layout, width: float) -> np.ndarray:
    p = layout.particles
    pos = p.pos[: p.n]
    r = np.hypot(pos[:, 0] - case.center[0], pos[:, 1] - case.center[1])
    return (p.kind[: p.n] == FLUID) & (r < case.radius + width)


def test_packing_balances_the_fluid_next_to_the_body():
    """Next to the surface the lattice's particles feel a net concentration gradient (the body's rings do not
    continue the lattice); packing removes nearly all of it, and its largest shift decays to a thousandth of a
    spacing."""
    case, layout, _, info = packed(12)
    lattice_case, lattice_layout, _, _ = packed(12, start="lattice")
    ring = near_surface(case, layout, 3 * case.dx)
    assert near_surface(lattice_case, lattice_layout, 3 * case.dx).sum() == ring.sum()
    before = imbalance(lattice_case, lattice_layout)[near_surface(lattice_case, lattice_layout, 3 * case.dx)]
    after = imbalance(case, layout)[ring]
    # measured: 0.011 and 0.020 of the lattice's
    assert after.max() < 0.05 * before.max()
    assert np.median(after) < 0.1 * np.median(before)
    assert info["relax_sweeps"] == SWEEPS and info["relax_residual"] < 1e-3


def test_packing_starts_the_rear_of_the_body_alike_at_odd_and_even_resolution():
    """The lattice puts a column on the rear surface point at odd D/dx and half a spacing off at even D/dx (nearest
    fluid 0.5 dx against 0.71 dx from it); after packing the nearest fluid sits at the same distance in spacings at
    D/dx 11 and 12, and no fluid is left closer than 0.3 dx to the surface."""
    lattice = [nearest_to_rear(res, "lattice")[0] for res in (11, 12)]
    assert abs(lattice[0] - lattice[1]) > 0.15
    (odd, gap_odd), (even, gap_even) = nearest_to_rear(11, "relaxed"), nearest_to_rear(12, "relaxed")
    assert abs(odd - even) < 0.02
    assert min(gap_odd, gap_even) > 0.3


def test_packing_moves_only_the_fluid_inside_its_region():
    case, layout, before, _ = packed(10, sweeps=300)
    p = layout.particles
    n = p.n
    moved = np.hypot(*(p.pos[:n] - before).T) > 0.0
    region = near_surface(case, layout, case.diameter)  # relax_radius 1 D, judged at the final positions
    r0 = np.hypot(before[:, 0] - case.center[0], before[:, 1] - case.center[1])
    assert not moved[p.kind[:n] != FLUID].any()
    assert not moved[r0 > case.radius + case.diameter].any()
    assert moved[region].mean() > 0.5
    _, lattice_layout, _, _ = packed(10, start="lattice")
    np.testing.assert_array_equal(p.mass[:n], lattice_layout.particles.mass[:n])
    np.testing.assert_array_equal(p.rho[:n], lattice_layout.particles.rho[:n])
    assert relaxed_start(case, channel_layout(case, body=False)) == {}


@pytest.mark.parametrize("key,value", [("relax_sweeps", 0), ("relax_radius", 0.0), ("fluid_start", "packed")])
def test_packing_parameters_are_checked_before_any_compute(key, value):
    with pytest.raises(ConfigError, match=f"numerics.{key}"):
        derive({"scene": "channel", "resolution": 10, "numerics": {"fluid_start": "relaxed", key: value}})
