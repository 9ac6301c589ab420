"""The scheme pieces beside the paper's method, and the run loop's bookkeeping of particle rows.

Row bookkeeping: a compaction or a growth of the particle arrays must move the solver's per-particle
arrays with the particles; a reused row must not keep a boundary particle's fields; the body force
sums only BOUNDARY particles.  The density filter must keep the leapfrog increment.  The scheme
bundles compose through Hydra, every slot stays overridable, and the conf/scheme files are those of
sphstudy.schemes.BUNDLES.  Open boundaries: uniform flow through an empty box keeps its particle count
and mean density, and a pressure pulse leaves through the characteristic outlet with little reflection.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sphstudy.config import Numerics, derive
from sphstudy.registry import BOUNDARY, DEAD, FLUID, INFLOW, OUTFLOW
from sphstudy.run import cylinder_run, lift_growing, run_case, steady_state
from sphstudy.schemes import BUNDLES, scheme_group_text
from sphstudy.solver.forces import body_force_sums
from sphstudy.solver.numba.core import SolverSettings
from sphstudy.solver.physics import pressure

ROOT = Path(__file__).resolve().parents[1]
MODERN = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"}


def tiny(**cfg):
    base = {"re": 60.0, "resolution": 8, "t_end": 1.0}
    return cylinder_run(derive({**base, **cfg}))


# -- row bookkeeping -----------------------------------------------------------------------------------
def test_compaction_moves_the_solvers_rows_with_the_particles():
    run = tiny()
    for _ in range(20):
        run.advance()
    p, s = run.scene.particles, run.backend.solver
    n = p.n
    kill = np.zeros(n, dtype=bool)
    kill[::7] = True
    kill[p.kind[:n] == BOUNDARY] = False
    keep = ~kill & (p.kind[:n] != DEAD)
    before = {name: getattr(s, name)[:n][keep].copy() for name in s.PER_PARTICLE}
    pos_before = p.pos[:n][keep].copy()
    p.kind[:n][kill] = DEAD
    run.compact()
    m = p.n
    assert m == int(keep.sum())
    assert np.array_equal(p.pos[:m], pos_before)
    for name, values in before.items():
        assert np.array_equal(getattr(s, name)[:m], values), f"{name} was not moved with its particles"
    # the freed rows carry nothing of what was there
    assert not p.body[m:n].any() and not p.normal[m:n].any() and not p.depth[m:n].any()
    assert (p.kind[m:n] == DEAD).all()
    assert np.isinf(s.min_r2[m:n]).all() and not s.acc_p[m:n].any()


def test_growth_keeps_the_solvers_rows():
    run = tiny()
    run.advance()
    p, s = run.scene.particles, run.backend.solver
    n = p.n
    acc = s.acc_p[:n].copy()
    min_r2 = s.min_r2[:n].copy()
    p.ensure_capacity(p.pos.shape[0])  # at least doubles the capacity
    s.resize()
    assert s.acc_p.shape[0] == p.pos.shape[0] == s.vel_prev.shape[0]
    assert np.array_equal(s.acc_p[:n], acc) and np.array_equal(s.min_r2[:n], min_r2)
    assert np.array_equal(run.backend.solver.body_sums(), body_force_sums(p.body, p.kind, p.mass, s.acc_p, s.acc_v,
                                                                   s.acc_uniform, p.n))


def test_a_reused_row_is_not_a_body_particle():
    """An inflow particle written into a row that held a body particle must not count in the force."""
    run = tiny()
    run.advance()
    p, s = run.scene.particles, run.backend.solver
    ref = s.body_sums().copy()
    body_rows = np.flatnonzero(p.body[: p.n])
    # a non-boundary particle whose row still carries the body flag (a stale row)
    row = int(np.flatnonzero(p.kind[: p.n] == FLUID)[0])
    p.body[row] = True
    s.acc_p[row] = (1e3, 1e3)
    assert np.array_equal(s.body_sums(), ref)
    p.body[row] = False
    # and update_buffers resets the wall fields of the rows it fills
    p.kind[body_rows[:5]] = DEAD
    run.compact()
    n_before = p.n
    while p.n == n_before or p.n < n_before:
        run.advance()
    new = slice(n_before, p.n)
    assert not p.body[new].any() and not p.normal[new].any() and not p.depth[new].any()


def test_density_filter_keeps_the_leapfrog_increment():
    """After a filter rho - rho_prev is what it was: the next leapfrog step adds 2 dt D once (with a
    filter period that is not a multiple of the Euler period, rho_prev = rho_filtered doubled it)."""
    run = tiny(numerics={"euler_period": 30})
    s, p = run.backend.solver, run.scene.particles
    for _ in range(13):
        run.advance()
    fluid = p.kind[: p.n] == FLUID
    gap = (p.rho[: p.n] - s.rho_prev[: p.n])[fluid]
    rho = p.rho[: p.n][fluid].copy()
    assert np.abs(gap).max() > 0
    s.filter_density()
    assert not np.allclose(p.rho[: p.n][fluid], rho)  # the filter did act
    np.testing.assert_allclose((p.rho[: p.n] - s.rho_prev[: p.n])[fluid], gap, rtol=0, atol=1e-13)


def test_solver_and_run_share_one_set_of_defaults():
    num, settings = Numerics(), SolverSettings(kernel="quintic", viscosity="morris", eos="background", h=0.1,
                                               cs=10.0, nu=0.01)
    for key in ("euler_period", "beta_max", "c_cfl", "c_visc", "c_force", "density_filter",
                "density_filter_period", "body_density", "shifting", "shift_coef", "delta_coef"):
        assert getattr(settings, key) == getattr(num, key), key
    assert tiny().recorders[0].interval_mean  # the schema's force_sampling default is what the run uses


# -- the scheme bundles ---------------------------------------------------------------------------------
def test_scheme_group_files_are_generated_from_the_bundles():
    for name in BUNDLES:
        assert (ROOT / "conf" / "scheme" / f"{name}.yaml").read_text() == scheme_group_text(name)


def test_scheme_bundles_compose_and_every_slot_stays_overridable():
    from hydra import compose, initialize_config_dir

    from sphstudy.cli import conf_dir, split
    from sphstudy.config import validate

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        paper = validate(split(compose("config"))[0])
        modern = validate(split(compose("config", overrides=["scheme=modern"]))[0])
        mixed = validate(split(compose("config", overrides=["scheme=modern", "wall=paper"]))[0])
    assert all(paper[k] == BUNDLES["paper"][k] for k in MODERN)
    assert all(modern[k] == v for k, v in MODERN.items()) and modern["numerics"]["c_visc"] == 0.125
    assert mixed["wall"] == "paper" and mixed["integrator"] == "kdk"
    assert paper["numerics"]["c_visc"] == Numerics().c_visc


def test_adami_wall_with_a_paper_wall_option_is_refused():
    from sphstudy.config import ConfigError

    with pytest.raises(ConfigError, match="numerics.body_density"):
        derive({"wall": "adami", "numerics": {"body_density": "fluid_average"}})
    with pytest.raises(ConfigError, match="integrator"):
        derive({"integrator": "rk4"})


# -- the steady rule ------------------------------------------------------------------------------------
def test_steady_rule_waits_while_the_lift_grows():
    """Cd flat, lift growing by e^(0.3 t*) toward shedding: not steady; the same lift at a constant
    amplitude below the shedding threshold is steady by the mean rule."""
    rule = {"t_min": 10.0, "window": 4.0, "tol": 0.005, "periods": 4, "cl_threshold": 0.02, "smooth": 1.0,
            "lift_growth": 1.1}
    t = np.arange(0, 30.0, 0.05)
    cd = np.full_like(t, 1.8)
    growing = 1e-4 * np.exp(0.3 * t) * np.sin(2 * np.pi * 0.15 * t)  # amplitude 0.008 at t* 30
    assert lift_growing(t, growing, rule)
    assert steady_state(t, cd, growing, rule) is None
    constant = 0.008 * np.sin(2 * np.pi * 0.15 * t)
    assert not lift_growing(t, constant, rule)
    for phase in np.linspace(0, 2 * np.pi, 12):  # a steady lift of period 7 t* (St 0.14) at any phase
        assert not lift_growing(t, 0.05 * np.sin(2 * np.pi * 0.14 * t + phase), rule)
    assert steady_state(t, cd, constant, rule) is not None
    # noise far below the threshold does not hold a run back
    noise = 1e-4 * np.random.default_rng(1).standard_normal(t.size)
    assert not lift_growing(t, noise, rule)


# -- open boundaries ------------------------------------------------------------------------------------
def empty_box(t_end: float, **cfg):
    """Uniform flow through an empty 4 x 2 D box at D/dx 10: the fluid count, averaged over each inflow
    column period dx / U (a whole lattice column crosses each threshold once a period, at phases of its
    own, so the instant count steps by a column: 3 % here), and the mean fluid density, both over time."""
    case = derive({"re": 60.0, "resolution": 10, "domain": "rectangle", "side": 4.0, "t_end": t_end, **cfg})
    run = cylinder_run(case, body=False)
    p, s = run.scene.particles, run.backend.solver
    period = case.dx / case.velocity
    counts, means, window, weights = [], [], 0.0, 0.0
    while s.time < t_end:
        run.advance()
        fluid = p.kind[: p.n] == FLUID
        window += s.dt * fluid.sum()
        weights += s.dt
        if weights >= period:
            counts.append(window / weights)
            window = weights = 0.0
        means.append(float(p.rho[: p.n][fluid].mean()))
    return np.array(counts), np.array(means)


def test_uniform_flow_through_an_empty_box_keeps_count_and_density():
    """The modern scheme's buffers (ramped start, characteristic buffers; no shift) for t* 50: count within 0.2 %,
    mean density within 0.1 % (measured: the count exact to a column, the density to 8e-5 during the ramp)."""
    counts, means = empty_box(50.0, **dict(MODERN, regularisation="none"), numerics=dict(BUNDLES["modern"]["numerics"]))
    assert np.abs(counts / counts[0] - 1).max() <= 0.002, (counts.min(), counts.max())
    assert np.abs(means - 1.0).max() <= 1e-3


def test_uniform_flow_through_an_empty_box_under_the_modern_bundle():
    """The bundle, shift included, for t* 20: the count within 0.5 %, the mean density within 0.1 % (measured to
    t* 50: the count at most 0.33 % off, at t* 7.7, and 0.08 % at the end; with beta 0.07 it drifts to -0.46 %)."""
    counts, means = empty_box(20.0, **MODERN, numerics=dict(BUNDLES["modern"]["numerics"]))
    assert np.abs(counts / counts[0] - 1).max() <= 0.005, (counts.min(), counts.max())
    assert np.abs(means - 1.0).max() <= 1e-3


@pytest.mark.xfail(strict=True, reason="the paper's buffers (u and rho0 imposed at the inlet, every field frozen "
                                       "at the outlet) leave the pressure level free: measured, the whole box's "
                                       "velocity oscillates from t* 8 and the count falls 66 % by t* 20")
def test_uniform_flow_through_an_empty_box_paper_buffers():
    counts, means = empty_box(50.0)
    assert np.abs(counts / counts[0] - 1).max() <= 0.002 and np.abs(means - 1.0).max() <= 1e-3


def box_density_error(buffer_mass: str, beta: float, t_end: float) -> float:
    """The largest |rho - rho0| / rho0 of the fluid over a run of uniform flow through the empty 4 x 2 D box
    (D/dx 10) under the modern scheme's buffers (no shift: it is the buffers' mass that is measured), stopping early
    once it passes 0.5."""
    case = derive({"re": 60.0, "resolution": 10, "domain": "rectangle", "side": 4.0, "t_end": t_end,
                   **dict(MODERN, regularisation="none"), "beta": beta,
                   "numerics": dict(BUNDLES["modern"]["numerics"], buffer_mass=buffer_mass)})
    run = cylinder_run(case, body=False)
    p, s = run.scene.particles, run.backend.solver
    worst = 0.0
    while s.time < t_end and worst < 0.5:
        run.advance()
        fluid = p.kind[: p.n] == FLUID
        worst = max(worst, float(np.abs(p.rho[: p.n][fluid] / case.rho0 - 1.0).max()))
    return worst


def test_buffers_that_keep_their_volume_hold_a_high_background_pressure():
    """beta 1.0 (P0 = 100 rho0 U^2): buffers whose mass follows the density they are given keep the box's
    density within 3 % to t* 3 (measured 0.013 at most)."""
    assert box_density_error("volume", 1.0, 3.0) < 0.03


@pytest.mark.xfail(strict=True, reason="buffers of fixed mass take the density of the bins' pressure, not of "
                                       "their spacing, and the volume error times P0 pushes the fluid beside "
                                       "them: measured, the density error 0.18 by t* 1 and 0.93 by t* 2")
def test_buffers_of_fixed_mass_hold_a_high_background_pressure():
    assert box_density_error("fixed", 1.0, 3.0) < 0.03


def test_buffer_particles_keep_their_volume_when_given_a_density():
    """numerics.buffer_mass=volume: the buffers' density is set from the bins' pressure and their mass
    follows it (m / rho unchanged); a new inflow particle has its parent's volume at rho_in."""
    from sphstudy.solver.boundaries import characteristic_state, update_buffers

    pos = np.array([[0.05, 0.5], [0.5, 0.5], [4.95, 0.5], [5.3, 0.5], [0.0, 0.0]])
    vel = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    rho = np.array([1.0, 1.01, 1.02, 0.99, 0.0])
    kind = np.array([INFLOW, FLUID, FLUID, OUTFLOW, DEAD], dtype=np.int8)
    volume_before = np.array([0.01, 0.01, 0.01, 0.0101 / 0.99, 0.0])
    for keep in (False, True):
        r, m = rho.copy(), volume_before * rho
        state = np.zeros((1, 6))
        characteristic_state(pos, vel.copy(), r, kind, 4, 0.1, 5.0, 0.6, 0.0, 1.0, 1.0, 1, 1.0, 10.0, 7.0, 0.0,
                             state, 0, m, keep)
        buffers = (kind == INFLOW) | (kind == OUTFLOW)
        assert not np.allclose(r[buffers], rho[buffers])  # the densities were set from the pressure
        if keep:
            np.testing.assert_allclose(m[buffers] / r[buffers], volume_before[buffers], rtol=1e-14)
        else:
            np.testing.assert_array_equal(m, volume_before * rho)
    m = volume_before * rho
    r = rho.copy()
    r[0] = 1.004
    m[0] = 0.01 * 1.004
    pos[0, 0] = 0.15  # past x_in: it enters, and a new inflow particle is made upstream
    n, *_ = update_buffers(pos, vel, r, vel.copy(), r.copy(), m, kind, np.zeros((5, 2)), np.zeros(5),
                           np.zeros(5, dtype=bool), 4, 0.1, 5.0, 5.5, 0.3, 1.0, 1.0, -1.0, 0, 0.0, 1.0, True)
    assert n == 5 and kind[4] == INFLOW and r[4] == 1.0
    assert m[4] == pytest.approx(0.01 * 1.0, rel=1e-14)


def test_buffer_mass_volume_needs_characteristic_buffers():
    from sphstudy.config import ConfigError

    with pytest.raises(ConfigError, match="numerics.buffer_mass.*open_boundary=characteristic"):
        derive({"re": 60.0, "resolution": 8, "numerics": {"buffer_mass": "volume"}})
    with pytest.raises(ConfigError, match="numerics.buffer_mass.*one of fixed, volume"):
        derive({"re": 60.0, "resolution": 8, **MODERN, "numerics": {"buffer_mass": "mass"}})


def pulse_run(open_boundary: str, side: float):
    """A right-going acoustic pulse, p' = A exp(-((x - x0)/w)^2), u' = p'/(rho0 Cs), in a uniform stream
    through an empty box of length ``side`` D (D/dx 10): a function advancing the run to a time and
    returning the pressure profile (fluid pressure averaged over y in bins of 2 dx from the inlet),
    the bins, the run's outlet threshold and A.  The modern scheme's pieces without the shift and with the paper's
    background pressure: the outlet is what is measured."""
    cfg = dict(MODERN, regularisation="none", beta=0.07, start="impulsive", open_boundary=open_boundary, re=60.0,
               resolution=10,
               domain="rectangle", side=side, t_end=1.0, numerics=dict(BUNDLES["modern"]["numerics"]))
    case = derive(cfg)
    run = cylinder_run(case, body=False)
    p, s = run.scene.particles, run.backend.solver
    amp, x0, width = 0.002 * case.rho0 * case.cs**2, 1.5, 0.4
    fluid = p.kind[: p.n] == FLUID
    dp = np.where(fluid, amp * np.exp(-(((p.pos[: p.n, 0] - x0) / width) ** 2)), 0.0)
    p.rho[: p.n] += dp / case.cs**2
    p.vel[: p.n, 0] += dp / (case.rho0 * case.cs)
    edges = np.arange(run.scene.x_in, run.scene.x_out + 1e-9, 2 * case.dx)

    def profile_at(t):
        while s.time < t:
            run.advance()
        fluid = p.kind[: p.n] == FLUID
        pr = pressure(2, 1.0, case.rho0, case.cs, case.p0) + case.cs**2 * (p.rho[: p.n][fluid] - case.rho0)
        idx = np.digitize(p.pos[: p.n][fluid, 0], edges)
        count = np.bincount(idx, None, len(edges) + 1)[1:-1]
        return np.bincount(idx, pr, len(edges) + 1)[1:-1] / np.maximum(count, 1) - case.p0

    return profile_at, edges, run.scene.x_out, amp, case


def pulse_reflection(open_boundary: str) -> tuple[float, float]:
    """(reflected, incident) pressure amplitudes relative to A: the largest difference between the pressure
    profile of a 6 D box and that of a 12 D box over the 6 D box's fluid, after the pulse has left the 6 D
    box, and the pulse's amplitude on arrival.  The long box's outlet is too far to be seen in that time,
    so the difference is what the short box's outlet sends back, whatever the initial condition leaves
    behind (its density perturbation also leaves a weak trace convected at U, the same in both boxes)."""
    short, edges, x_out, amp, case = pulse_run(open_boundary, 6.0)
    long_, _, _, _, _ = pulse_run(open_boundary, 12.0)
    common = slice(0, len(edges) - 1)
    t_gone = (x_out - 1.5 + 3 * 0.4) / (case.cs + case.velocity)
    reflected = incident = 0.0
    for t in np.arange(0.02, t_gone + 2 * x_out / case.cs, 0.02):
        a, b = short(t), long_(t)[common]
        if t < t_gone:
            incident = max(incident, float(np.abs(b[-10:]).max()))
        else:
            reflected = max(reflected, float(np.abs(a - b).max()))
    return reflected / amp, incident / amp


def test_pressure_pulse_leaves_through_the_characteristic_outlet():
    reflected, incident = pulse_reflection("characteristic")
    assert incident > 0.5  # the pulse did reach the outlet
    assert reflected < 0.05 * incident, f"reflected {reflected / incident:.1%} of the arriving pulse"


def test_outflow_particles_follow_the_fluid_under_the_characteristic_outlet():
    run = tiny(**MODERN, numerics=dict(BUNDLES["modern"]["numerics"]))
    for _ in range(30):
        run.advance()
    p = run.scene.particles
    out = p.kind[: p.n] == OUTFLOW
    assert out.any() and np.isfinite(p.vel[: p.n][out]).all() and (p.rho[: p.n][out] > 0).all()


def whole_and_resumed(case, t_stop: float, ckpt: Path):
    """(the run of ``case`` uninterrupted, the same run stopped at ``t_stop``, checkpointed to ``ckpt`` and resumed),
    sampled alike, for the bit-for-bit resume tests."""
    whole = run_case(case)
    first = cylinder_run(case)
    first.sample()
    while first.backend.solver.time < t_stop:
        first.advance()
        if first.backend.solver.time >= first.next_sample + case.numerics["sample_every"] - 1e-12:
            first.next_sample += case.numerics["sample_every"]
            first.sample()
    first.save_checkpoint(ckpt)
    return whole, run_case(case, checkpoint=ckpt)


@pytest.mark.parametrize("integrator", ["kdk", "kdk_one_search"])
def test_modern_run_resumes_bit_for_bit_from_a_checkpoint(tmp_path, integrator):
    """Kick-drift-kick carries the last right-hand side into the next step and the characteristic buffers
    carry their state: a run stopped at a checkpoint, during the ramp, and resumed ends where the
    uninterrupted run ends, bit for bit (the kept neighbour lists of kdk_one_search live within a step)."""
    cfg = dict(MODERN, re=60.0, resolution=8, side=6.0, t_end=0.6, steady={"enabled": False}, integrator=integrator,
               numerics=dict(BUNDLES["modern"]["numerics"], final_snapshot=True))
    whole, resumed = whole_and_resumed(derive(cfg), 0.3, tmp_path / "checkpoint.npz")
    assert resumed.steps == whole.steps
    for key in ("cd", "cl", "max_density_error", "n_fluid"):
        np.testing.assert_array_equal(resumed.series[key], whole.series[key], err_msg=key)
    np.testing.assert_array_equal(resumed.snapshots[-1]["pos"], whole.snapshots[-1]["pos"])


def test_paper_scheme_reproduces_its_stored_history():
    """The paper's scheme is the code it was before the modern pieces joined: Re 60, D/dx 12, to t* 1.5
    (655 steps), against the history that code wrote (tests/data/paper_history.npz; equal to the last bits on
    the machine it was made on, 1e-10 allowed for another CPU's vector code)."""
    stored = np.load(ROOT / "tests" / "data" / "paper_history.npz")
    result = run_case(derive({"re": 60.0, "resolution": 12, "t_end": 1.5}))
    for key in stored.files:
        # the lift of this symmetric start is round-off around zero (1e-11), which the vector code's order of
        # summation changes from one build to the next; it is held to 1e-9 absolute, the rest to 1e-10 relative
        np.testing.assert_allclose(result.series[key], stored[key], rtol=1e-10,
                                   atol=1e-9 if key.startswith("cl") else 1e-12, err_msg=key)


def test_renormalised_delta_sph_leaves_a_smooth_density_field_alone():
    """At rest, the density rate is the delta-SPH term alone.  For rho = rho0 (1 + eps (x^2 + y^2 / 2)) the
    Molteni-Colagrossi term is delta h Cs lap(rho) = 3 eps delta h Cs rho0 in the interior (within 15 %: the
    volumes m / rho vary with the field);
    the renormalised form (Antuono et al. 2010), once a density pass has given it the gradients, is
    more than 30 times smaller there."""
    from sphstudy.solver.numba.core import Box, Particles, Solver

    n, eps = 24, 0.05
    dx = 1.0 / n
    gx, gy = np.meshgrid((np.arange(n) + 0.5) * dx, (np.arange(n) + 0.5) * dx)
    pos = np.c_[gx.ravel(), gy.ravel()]
    rho = 1.0 + eps * (pos[:, 0] ** 2 + 0.5 * pos[:, 1] ** 2)
    interior = np.all((pos > 0.3) & (pos < 0.7), axis=1)
    rates = {}
    for form in ("molteni", "antuono"):
        settings = SolverSettings(kernel="quintic", viscosity="morris", eos="linear", h=1.1 * dx, cs=10.0, nu=0.01,
                                  density="delta", integrator="kdk", delta_form=form)
        solver = Solver(settings, Box((0.0, 0.0), (1.0, 1.0), (False, False)),
                        Particles(pos=pos.copy(), vel=np.zeros_like(pos), rho=rho.copy(),
                                  mass=np.full(len(pos), dx * dx), kind=np.full(len(pos), FLUID)))
        solver.continuity()
        solver.continuity()  # the second pass uses the gradients of the first
        rates[form] = solver.drho[: len(pos)][interior]
    expected = 3 * eps * 0.1 * 1.1 * dx * 10.0
    np.testing.assert_allclose(rates["molteni"], expected, rtol=0.15)
    assert np.abs(rates["antuono"]).max() < expected / 30
