"""The run loop knows the scene and the backend only through their interfaces: a toy engine and a toy scene
(no SPH) run through the same loop, recorders and observers; the Numba backend satisfies the interface;
and the split pieces reproduce, to the last bits, the histories the code wrote before it was split."""
import math
from pathlib import Path

import numpy as np
import pytest

from sphstudy.config import derive
from sphstudy.loop import Run
from sphstudy.observers import DiagnosticsRecorder, ForceRecorder, StabilityCheck, SteadyStop
from sphstudy.run import cylinder_run, run_case
from sphstudy.solver.backend import BACKENDS, Backend, NumbaBackend

ROOT = Path(__file__).resolve().parents[1]


class ToyBackend:
    """A body in a prescribed force history Fx(t) = q (2 + sin t) (q the dynamic pressure times D), with
    dt growing step by step, so interval means are not plain averages; NaN force from ``t_nan`` on."""

    name = "toy"

    def __init__(self, q, t_nan=math.inf):
        self.q, self.t_nan = q, t_nan
        self.time, self.dt, self.steps, self.n = 0.0, 0.0, 0, 10
        self._force_time = 0.0

    def step(self):
        self._force_time = self.time  # the step's force is that of its start
        self.dt = 0.01 * (1.0 + 0.5 * (self.steps % 3))
        self.time += self.dt
        self.steps += 1

    def body_sums(self):
        fx = math.nan if self._force_time >= self.t_nan else self.q * (2.0 + math.sin(self._force_time))
        return np.array([fx, 0.0, 0.0, 0.0, 0.0, 0.0])

    def fluid_diagnostics(self, rho0, center, radius, clump_r2):
        return {"max_density_error": 0.0, "kinetic_energy": 1.0, "n_fluid": 10.0, "clearance": 1.0,
                "min_pair": 1.0, "clumped_fraction": 0.0}

    def snapshot_fields(self):
        return {"pos": np.zeros((1, 2)), "vel": np.zeros((1, 2)), "rho": np.ones(1)}

    def probe_values(self, points, linear=False):
        return np.zeros((len(points), 3))

    def ring_force(self, center, radius, spacing):  # the circle sees the same force as the body's particles
        return self.body_sums()[0], 0.0, 0.0, 0.0

    def ensure_room(self, extra): pass

    def compact(self): pass

    def dead_count(self): return 0

    def set_body_accel(self, ax, ay): pass

    def invalidate_rhs(self): pass

    def set_time(self, t): self.time = t

    def impose_inflow(self, kinds, u, profile_code, y0, height): pass

    def update_buffers(self, *args): return 0.0, 0.0, 0

    def characteristic_state(self, *args): pass

    def state(self): return {"clock": np.array([self.time, self.steps, self.dt])}

    def restore(self, d):
        self.time, self.steps, self.dt = float(d["clock"][0]), int(d["clock"][1]), float(d["clock"][2])

    def threads(self): return 1


class ToyScene:
    def __init__(self):
        self.updates = 0

    def body(self): return (0.0, 0.0), 0.5

    def summary(self): return {}

    def start(self, backend): pass

    def update(self, backend): self.updates += 1

    def take_mass_flux(self): return 0.0, 0.0

    def state(self): return {}

    def restore(self, d): pass


def toy_run(t_nan=math.inf):
    case = derive({"re": 60.0, "resolution": 8})
    q = 0.5 * case.rho0 * case.velocity ** 2 * case.diameter
    return case, Run(case, ToyScene(), ToyBackend(q, t_nan), [ForceRecorder(case), DiagnosticsRecorder(case)])


def test_both_engines_satisfy_the_backend_interface():
    case = derive({"re": 60.0, "resolution": 8})
    assert isinstance(cylinder_run(case).backend, Backend) and isinstance(toy_run()[1].backend, Backend)
    assert BACKENDS["numba"] is NumbaBackend


def test_the_loop_samples_interval_means_of_a_toy_engine_and_stops_when_steady():
    """With no SPH at all: each sample is the dt-weighted mean of the steps' forces since the last one, the
    scene updates once per step, and the steady rule stops a constant-mean history after t_min + 3 windows."""
    case, run = toy_run()
    stop = run.run_to(3.0, 0.5, [StabilityCheck(case)])
    assert stop is None and run.scene.updates == run.backend.steps
    t = np.asarray(run.series["t"])
    cd = np.asarray(run.series["cd"])
    # the samples' expected values from the same step sequence, summed here in plain Python
    toy = ToyBackend(1.0)
    expected, num, den, next_sample = [], 0.0, 0.0, 0.0
    while toy.time < 3.0 - 1e-12:
        toy.step()
        num += toy.dt * toy.body_sums()[0]
        den += toy.dt
        if toy.time >= next_sample + 0.5 - 1e-12:
            next_sample += 0.5
            expected.append(num / den)
            num = den = 0.0
    assert len(t) == len(expected) + 1 and t[0] == 0.0
    np.testing.assert_allclose(cd[1:], expected, rtol=1e-12)

    case, run = toy_run()
    rule = dict(case.steady, tol=0.5)  # 2 + sin t has window means within 50 % of each other
    stop = run.run_to(60.0, 0.25, [StabilityCheck(case), SteadyStop(rule)])
    assert stop is not None and stop.status == "ok" and stop.reason == "steady"
    t_stop = rule["t_min"] + 3 * rule["window"]
    assert run.series["t"][-1] == pytest.approx(t_stop, abs=0.3)
    w = rule["window"]  # the answer is the mean of 2 + sin t over the last window
    assert stop.steady["cd"] == pytest.approx(2.0 + (math.cos(t_stop - w) - math.cos(t_stop)) / w, abs=0.02)


def test_the_loop_records_a_toy_engines_failure_and_stops():
    case, run = toy_run(t_nan=5.0)
    stop = run.run_to(20.0, 0.25, [StabilityCheck(case)])
    assert stop.status == "unstable" and stop.reason.startswith("nan")
    assert 5.0 <= stop.t_fail <= 5.3 and math.isnan(run.series["cd"][-1]) and math.isfinite(run.series["cd"][-2])


def test_the_modern_scheme_reproduces_its_stored_history():
    """scheme=modern, Re 60, D/dx 12, to t* 1.5 (725 steps), against the history the code wrote before its
    run loop, scene and backend were separate pieces (tests/data/modern_history.npz; equal to the last bits on
    the machine it was made on, 1e-10 allowed for another CPU's vector code)."""
    stored = np.load(ROOT / "tests" / "data" / "modern_history.npz")
    result = run_case(derive({"re": 60.0, "resolution": 12, "t_end": 1.5, "wall": "adami",
                              "open_boundary": "characteristic", "density": "delta", "integrator": "kdk",
                              "start": "ramp", "numerics": {"c_visc": 0.125, "delta_form": "antuono"}}))
    for key in stored.files:
        # the lift of this symmetric start is round-off around zero (1e-11), which the vector code's order of
        # summation changes from one build to the next; it is held to 1e-9 absolute, the rest to 1e-10 relative
        np.testing.assert_allclose(result.series[key], stored[key], rtol=1e-10,
                                   atol=1e-9 if key.startswith("cl") else 1e-12, err_msg=key)


def test_the_config_allows_exactly_the_registered_backends():
    """The validation's list of backends (read before any compute, without importing the engines) and the
    backend registry name the same engines."""
    from sphstudy.config import BACKENDS as ALLOWED

    assert set(ALLOWED) == set(BACKENDS)
