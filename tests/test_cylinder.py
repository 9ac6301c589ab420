"""The cylinder scene end to end on a tiny case (issue: flow past a circular cylinder, item 1)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sphstudy import store
from sphstudy.config import derive
from sphstudy.registry import BOUNDARY, FLUID, INFLOW, OUTFLOW
from sphstudy.run import run_case, steady_state
from sphstudy.scene import cylinder_scene

TINY = dict(resolution=10, side=8.0, re=20.0, t_end=10.0)
REGRESSION = json.loads((Path(__file__).parent / "data" / "regression.json").read_text())


@pytest.fixture(scope="module")
def tiny_run():
    case = derive(TINY)
    return case, run_case(case, stop_when_steady=False)


def test_scene_geometry():
    case = derive(dict(TINY, resolution=30))
    scene = cylinder_scene(case)
    p = scene.particles
    kinds = p.kind[: p.n]
    body = kinds == BOUNDARY
    r = np.hypot(*(p.pos[: p.n][body] - np.array(case.center)).T)
    assert r.max() == pytest.approx(case.radius - 0.5 * case.dx)
    assert p.mass[: p.n][body].sum() == pytest.approx(
        case.rho0 * math.pi * (case.radius**2 - (case.radius - case.body_layers * case.dx) ** 2), rel=1e-12)
    assert case.body_layers * case.dx >= case.support - 1e-12  # layers cover the kernel support
    assert abs(scene.hole_area_error) < 0.02  # the fluid sees a body of area pi R^2 within 2 %
    fluid_r = np.hypot(*(p.pos[: p.n][kinds == FLUID] - np.array(case.center)).T)
    assert fluid_r.min() >= case.radius
    x = p.pos[: p.n, 0]
    assert np.all(x[kinds == INFLOW] < scene.x_in) and np.all(x[kinds == OUTFLOW] >= scene.x_out)
    assert scene.x_in >= case.support and case.length - scene.x_out >= case.support


def test_surface_clearance_keeps_fluid_off_the_surface():
    """At D/dx 45 the lattice puts 8 fluid points within 0.01 dx of the surface; a clearance of 0.25 dx
    removes exactly the points closer than that and no others."""
    gaps = {}
    for clearance in (0.0, 0.25):
        case = derive(dict(TINY, resolution=45, numerics=dict(surface_clearance=clearance)))
        p = cylinder_scene(case).particles
        fluid = p.kind[: p.n] == FLUID
        gaps[clearance] = np.sort((np.hypot(*(p.pos[: p.n][fluid] - np.array(case.center)).T) - case.radius) / case.dx)
    assert np.count_nonzero(gaps[0.0] < 0.01) == 8
    assert gaps[0.25].min() >= 0.25
    kept = gaps[0.0][gaps[0.0] >= 0.25]
    assert np.array_equal(kept, gaps[0.25])


def test_tiny_run_is_sane(tiny_run):
    case, result = tiny_run
    s = result.series
    assert result.status == "ok", result.reason
    after = s["t"] > 1.0
    # inflow particles enter a whole lattice column at a time (ny particles every dx / U): judge the
    # count averaged over one column transit
    per_column = int(np.ceil(case.dx / case.velocity / case.numerics["sample_every"])) + 1
    n_fluid = np.convolve(s["n_fluid"], np.ones(per_column) / per_column, mode="same")[after][per_column:-per_column]
    assert np.max(np.abs(n_fluid - n_fluid.mean())) / n_fluid.mean() < 0.02
    interval = np.diff(s["t"])  # each sample's flux is the mass since the previous sample / elapsed time
    # inflow comes a lattice column at a time and outflow particle by particle (tens per sample):
    # balance the fluxes over the 5 t* after the start-up (the count settles 1.6 % low by t* ~ 5)
    late = s["t"] > 5.0
    mass_in = np.sum((s["mass_flux_in"][1:] * interval)[late[1:]])
    mass_out = np.sum((s["mass_flux_out"][1:] * interval)[late[1:]])
    t = s["t"][late]
    assert abs(mass_in - mass_out) / mass_in < 0.02, (mass_in, mass_out)
    assert mass_in / (t[-1] - t[0]) == pytest.approx(case.rho0 * case.velocity * case.width, rel=0.05)
    assert abs(np.mean(s["cl"][after])) < 0.02
    assert s["penetration"][-1] >= 0.0  # no fluid particle ends inside the cylinder
    assert all(np.all(np.isfinite(s[k])) for k in ("cd", "cd_pressure", "cd_viscous", "cl"))


def test_tiny_run_drag_stays_in_its_regression_band(tiny_run):
    """Mean Cd, pressure and viscous parts over t* 5-10 against the values stored in
    tests/data/regression.json (measured by tests/data/measure_regression.py, tolerance stated there)."""
    _, result = tiny_run
    reg = REGRESSION["cylinder"]
    assert REGRESSION["physics_version"] == store.PHYSICS_VERSION, "re-measure tests/data/regression.json"
    assert reg["config"] == TINY and result.status == reg["status"]
    s = result.series
    sel = (s["t"] > reg["window"][0]) & (s["t"] <= reg["window"][1])
    for key in ("cd", "cd_pressure", "cd_viscous"):
        assert np.mean(s[key][sel]) == pytest.approx(reg[f"{key}_mean"], rel=REGRESSION["rel_tol"]), key


def test_symmetric_start_keeps_lift_zero(tiny_run):
    """The scene is symmetric about the wake axis: before any shedding Cl stays at round-off."""
    _, result = tiny_run
    s = result.series
    assert np.max(np.abs(s["cl"][s["t"] < 2.0])) < 1e-6


def test_unstable_run_is_recorded_not_raised():
    case = derive(dict(TINY, t_end=1.0, limits=dict(max_density_error=1e-4)))
    result = run_case(case)
    assert result.status == "unstable"
    assert result.reason.startswith("density")
    assert 0 < result.t_fail <= 1.0
    assert len(result.series["t"]) >= 2 and result.series["t"][-1] == pytest.approx(result.t_fail)


def test_steady_rule_waits_for_the_probes_pressure_difference_when_asked():
    """With steady.dp_probes a settled Cd is not enough while dp still drifts (1 % per 4 t*); a settled dp lets
    the run stop; without the option dp is not looked at."""
    t = np.arange(0, 40, 0.05)
    rule = dict(t_min=10.0, window=4.0, tol=0.005, periods=4, cl_threshold=0.02, dp_probes=True)
    cd = np.full_like(t, 5.8)
    drifting = 3.5 * (1 - 0.0025 * t)
    assert steady_state(t, cd, np.zeros_like(t), rule, dp=drifting) is None
    assert steady_state(t, cd, np.zeros_like(t), dict(rule, dp_probes=False), dp=drifting) is not None
    found = steady_state(t, cd, np.zeros_like(t), rule, dp=np.full_like(t, 3.5))
    assert found is not None and "pressure difference" in found["rule"]
    # near dp = 0 the tolerance is taken on rho0 U^2: a noise of 0.001 around zero counts as steady
    assert steady_state(t, cd, np.zeros_like(t), rule, dp=0.001 * np.sin(t)) is not None


def test_steady_rule_mean_and_periodic():
    t = np.arange(0, 60, 0.05)
    rule = dict(t_min=10.0, window=4.0, tol=0.005, periods=4, cl_threshold=0.02)
    cd_flat = 1.5 + 0.5 * np.exp(-t)
    found = steady_state(t, cd_flat, np.zeros_like(t), rule)
    assert found is not None and found["cd"] == pytest.approx(1.5, rel=1e-3) and math.isnan(found["strouhal"])
    drifting = 1.5 + 0.01 * t
    assert steady_state(t, drifting, np.zeros_like(t), rule) is None
    st = 0.2
    cl = 0.3 * np.sin(2 * np.pi * st * t)
    cd = 1.4 + 0.02 * np.sin(4 * np.pi * st * t)
    found = steady_state(t, cd, cl, rule)
    assert found is not None
    assert found["strouhal"] == pytest.approx(st, rel=0.01)
    assert found["cl_amplitude"] == pytest.approx(0.3, rel=0.02)
    assert found["cd"] == pytest.approx(1.4, abs=2e-3)


def test_steady_rule_does_not_call_an_acoustic_lift_oscillation_shedding():
    """A regular lift at St 2.5 (an acoustic mode of the 8 D box, amplitude 0.2, seen through the 1 t*
    running mean at about 0.025) is not the wake's shedding: the mean rule decides and St stays empty."""
    t = np.arange(0, 40, 0.05)
    rule = dict(t_min=10.0, window=4.0, tol=0.005, periods=4, cl_threshold=0.02, smooth=1.0, st_max=1.0)
    cl = 0.2 * np.sin(2 * np.pi * 2.5 * t + 0.3)
    found = steady_state(t, 1.8 + 0.0 * t, cl, rule)
    assert found is not None and found["rule"].startswith("mean") and math.isnan(found["strouhal"])
    # without the bound the whole-period rule takes the oscillation for shedding
    found = steady_state(t, 1.8 + 0.0 * t, cl, dict(rule, st_max=np.inf))
    assert found["rule"].startswith("periodic") and found["strouhal"] > 2.0


def test_steady_rule_irregular_lift_falls_back_to_mean():
    """A lift above the threshold with no regular period (as in the base case at D/dx 30) must not
    block the mean rule; a drifting Cd must still be rejected."""
    t = np.arange(0, 40, 0.05)
    rule = dict(t_min=10.0, window=4.0, tol=0.005, periods=4, cl_threshold=0.02)
    rng = np.random.default_rng(3)
    # smooth random lift: a running sum of noise, amplitude ~0.15, no period
    cl = np.convolve(rng.normal(size=t.size), np.ones(40) / 40, mode="same")
    cl *= 0.15 / np.max(np.abs(cl))
    found = steady_state(t, 1.8 + 0.0 * t, cl, rule)
    assert found is not None and found["cd"] == pytest.approx(1.8)
    assert "not periodic" in found["rule"] and math.isnan(found["strouhal"])
    assert steady_state(t, 1.8 + 0.01 * t, cl, rule) is None


def test_lift_spectrum_finds_an_irregular_shedding_frequency_and_not_noise():
    """Shedding at St 0.3 whose amplitude wanders and whose phase jitters (so that the whole-period rule may
    not hold) is found by the spectral peak within its half resolution, with most of the power near it and
    far beyond what noise gives (Fisher's g test); broad-band noise of the same amplitude and a slow swing of
    two periods are not shedding; the start-up before t_from is left out."""
    from sphstudy.steady import lift_spectrum_peak, spectral_shedding

    rng = np.random.default_rng(5)
    t = np.arange(0, 50, 0.05)
    phase = 2 * np.pi * 0.3 * t + np.cumsum(rng.normal(0, 0.02, t.size))
    amplitude = 0.3 + 0.1 * np.sin(2 * np.pi * t / 17)
    cl = amplitude * np.sin(phase) + 0.05 * rng.normal(size=t.size)
    cl[t < 10] = 2.0 * np.sin(2 * np.pi * 0.08 * t[t < 10])  # a slow start-up swing that must not count
    found = lift_spectrum_peak(t, cl, t_from=10.0)
    assert found["resolution"] == pytest.approx(1 / 39.95)
    assert abs(found["strouhal"] - 0.3) <= 0.5 * found["resolution"]
    assert found["share"] > 0.8 and found["p_noise"] < 1e-6 and spectral_shedding(found)
    # the lift's particle noise is broad-band (St ~ 4 at D/dx 12): no shedding in it
    noise = lift_spectrum_peak(t, 0.3 * rng.normal(size=t.size), t_from=10.0)
    assert noise["share"] < 0.35 and noise["p_noise"] > 0.01 and not spectral_shedding(noise)
    # two periods of a slow swing over the record stand out too, but are not shedding
    slow = lift_spectrum_peak(t, np.sin(2 * np.pi * 0.05 * t), t_from=10.0)
    assert slow["p_noise"] < 0.01 and not spectral_shedding(slow)
    assert math.isnan(lift_spectrum_peak(t[:60], cl[:60], t_from=0.0)["strouhal"])


def test_outflow_threshold_freezes_or_imposes_density():
    """A fluid particle crossing x_out becomes OUTFLOW: it keeps its density (paper Section 2.4.2) or,
    with numerics.outflow_density = rho0, takes rho0 (Verlet history included); inflow is unaffected."""
    from sphstudy.solver.boundaries import update_buffers

    def one(rho_out):
        pos = np.array([[5.05, 0.5], [3.0, 0.5], [0.0, 0.0], [0.0, 0.0]])
        vel = np.array([[0.9, 0.1], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
        rho = np.array([1.05, 1.02, 0.0, 0.0])
        kind = np.array([FLUID, FLUID, 4, 4], dtype=np.int8)
        vel_prev, rho_prev = vel.copy(), rho.copy()
        n, m_in, m_out, removed = update_buffers(pos, vel, rho, vel_prev, rho_prev, np.full(4, 0.01), kind,
                                                 np.zeros((4, 2)), np.zeros(4), np.zeros(4, dtype=bool), 2,
                                                 0.5, 5.0, 5.5, 0.3, 1.0, 1.0, rho_out, 0, 0.0, 1.0, False)
        assert n == 2 and m_in == 0.0 and m_out == pytest.approx(0.01) and removed == 0
        assert kind[0] == OUTFLOW and kind[1] == FLUID and rho[1] == 1.02
        assert np.array_equal(vel[0], [0.9, 0.1])
        return rho[0], rho_prev[0]

    assert one(-1.0) == (1.05, 1.05)
    assert one(1.0) == (1.0, 1.0)


def test_steady_windows_start_after_t_min():
    """The mean rule compares three windows that all lie after t_min: with t_min 10 and windows of 4 t*
    no run can stop before t* 22, however flat its Cd."""
    rule = dict(t_min=10.0, window=4.0, tol=0.005, periods=4, cl_threshold=0.02)
    for t_end, found in ((21.9, False), (22.1, True)):
        t = np.arange(0, t_end, 0.05)
        assert (steady_state(t, np.full_like(t, 1.5), np.zeros_like(t), rule) is not None) == found


def test_force_sample_is_the_dt_weighted_mean_since_the_last_sample():
    """numerics.force_sampling: interval_mean records the dt-weighted mean of the steps' forces since
    the previous sample, instant the last step's (same motion in both)."""
    from sphstudy.run import cylinder_run

    runs = {mode: cylinder_run(derive(dict(TINY, resolution=8, side=5.0, numerics=dict(force_sampling=mode))))
            for mode in ("interval_mean", "instant")}
    forces, dts = [], []
    for _ in range(7):
        for run in runs.values():
            run.advance()
        s = runs["instant"].backend.solver
        forces.append(s.body_force()[0])
        dts.append(s.dt)
    for run in runs.values():
        run.sample()
    q = 0.5 * runs["instant"].case.rho0 * runs["instant"].case.velocity ** 2 * runs["instant"].case.diameter
    assert runs["instant"].series["cd_pressure"][-1] == pytest.approx(forces[-1] / q, rel=1e-12)
    expected = np.dot(forces, dts) / sum(dts) / q
    assert runs["interval_mean"].series["cd_pressure"][-1] == pytest.approx(expected, rel=1e-10)
    assert abs(forces[0] - forces[-1]) > 1e-6  # the steps' forces differ, so the two samples do too
    np.testing.assert_array_equal(runs["instant"].scene.particles.pos, runs["interval_mean"].scene.particles.pos)


def test_interval_mean_sampling_removes_the_inflow_alias():
    """The force oscillates with the inflow's column period dx/U.  Sampled at exactly that period
    (D/dx 10, sample_every 0.1) the instant samples see one phase; the interval mean agrees with
    20-times finer instant sampling (measured: 3.68 instant, 2.37 interval mean, 2.38 fine)."""
    base = dict(resolution=10, side=5.0, re=60.0, t_end=3.0, steady={"enabled": False},
                numerics={"final_snapshot": False})
    means = {}
    for name, numerics in {"instant": dict(force_sampling="instant", sample_every=0.1),
                           "interval_mean": dict(force_sampling="interval_mean", sample_every=0.1),
                           "fine": dict(force_sampling="instant", sample_every=0.005)}.items():
        result = run_case(derive(dict(base, numerics=dict(base["numerics"], **numerics))))
        t, cd = np.array(result.series["t"]), np.array(result.series["cd"])
        means[name] = cd[(t > 1.0) & (t <= 3.0)].mean()
    assert means["interval_mean"] == pytest.approx(means["fine"], rel=0.02)
    assert abs(means["instant"] - means["fine"]) > 0.1 * means["fine"]
