"""The start's cross-stream push (numerics.perturb_amplitude): the pulse's velocity is the integral of its
acceleration and returns to rest, and the uniform body force it becomes moves the fluid of an empty stream by
that velocity, then lets it go."""
from __future__ import annotations

import numpy as np

from sphstudy.config import derive
from sphstudy.registry import FLUID
from sphstudy.run import cylinder_run
from sphstudy.schemes import BUNDLES
from sphstudy.solver.boundaries import perturbation_velocity
from sphstudy.store import physics_config


def test_pulse_velocity_is_the_integral_of_its_acceleration_and_returns_to_rest():
    start, duration, amplitude = 1.5, 2.0, 0.3
    t = np.linspace(0.0, 5.0, 20001)
    v, dv = np.array([perturbation_velocity(x, start, duration, amplitude) for x in t]).T
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (dv[1:] + dv[:-1]) * np.diff(t))])
    assert np.abs(integral - v).max() < 1e-6
    assert abs(v.max() - amplitude) < 1e-6 and abs(t[v.argmax()] - (start + duration / 2)) < 1e-3
    assert v[t <= start].max() == 0.0 and v[t >= start + duration].max() == 0.0


def test_push_moves_the_fluid_of_an_empty_stream_and_lets_it_go():
    """Uniform flow through the empty 4 x 2 D box (modern scheme, D/dx 10), pushed with 0.1 U over t* 0.5-1.5:
    the mean cross-stream velocity of the fluid more than 2 D downstream of the inflow (there since before the push)
    follows the pulse (0.1 U at its middle) within 5 % of the amplitude, and is back under 5 % of it once the push
    has ended."""
    amplitude, start, duration = 0.1, 0.5, 1.0
    bundle = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"}
    case = derive({"re": 60.0, "resolution": 10, "domain": "rectangle", "side": 4.0, "t_end": 1.6, **bundle,
                   "numerics": dict(BUNDLES["modern"]["numerics"], perturb_amplitude=amplitude, perturb_start=start,
                                    perturb_time=duration)})
    run = cylinder_run(case, body=False)
    p, s = run.scene.particles, run.backend.solver
    t_unit = case.diameter / case.velocity
    worst = 0.0
    while s.time < case.t_end * t_unit:
        run.advance()
        fluid = (p.kind[: p.n] == FLUID) & (p.pos[: p.n, 0] > run.scene.x_in + 2.0 * case.diameter)
        v_mean = float(p.vel[: p.n][fluid, 1].mean()) / case.velocity
        expected = perturbation_velocity(s.time / t_unit, start, duration, amplitude)[0]
        worst = max(worst, abs(v_mean - expected))
    assert worst < 0.05 * amplitude, worst
    assert abs(v_mean) < 0.05 * amplitude


def test_no_push_keeps_the_hash_of_a_run_without_the_option():
    base = derive({"re": 60.0}).config
    assert "perturb_amplitude" not in physics_config(base)["numerics"]
    pushed = derive({"re": 60.0, "numerics": {"perturb_amplitude": 0.05}}).config
    assert physics_config(pushed)["numerics"]["perturb_amplitude"] == 0.05
