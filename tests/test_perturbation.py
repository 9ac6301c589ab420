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


def test_the_channels_spin_turns_the_surface_not_the_body_and_lifts_it_as_the_magnus_effect_does():
    """scene=channel with numerics.perturb_amplitude spins the body (sphstudy.channel.ChannelScene): at D/dx 8, Re 20,
    a surface speed of 0.3 U sin^2 over t* 0.2-1.2, the body's particles keep their places exactly, carry the
    rigid rotation at the pulse's speed while it lasts and rest after it, and the counter-clockwise turn against
    a stream from the left lifts the body downwards (Kutta-Joukowski: Cl = -2 pi v_s / U for potential flow, less
    in viscous flow) where the same run without the spin has a window-mean Cl near 0."""
    from test_channel import MODERN

    def lifts(amplitude):
        num = MODERN.get("numerics", {}) | {"perturb_amplitude": amplitude, "perturb_start": 0.2, "perturb_time": 1.0}
        case = derive(MODERN | {"scene": "channel", "resolution": 8, "re": 20.0, "t_end": 1.5, "numerics": num,
                                "channel": {"length": 5.0}})
        run = cylinder_run(case)
        p, s = run.scene.particles, run.backend.solver
        t_unit, cx, cy = case.diameter / case.velocity, *run.scene.center
        rest = p.pos[: p.n][p.body[: p.n]].copy()
        cl, worst_place, worst_speed = [], 0.0, 0.0
        while s.time < case.t_end * t_unit:
            run.advance()
            body = p.body[: p.n]
            worst_place = max(worst_place, float(np.abs(p.pos[: p.n][body] - rest).max()))
            speed = perturbation_velocity(s.time / t_unit, 0.2, 1.0, amplitude)[0] * case.velocity
            omega = speed / case.radius
            spun = np.column_stack([-omega * (rest[:, 1] - cy), omega * (rest[:, 0] - cx)])
            worst_speed = max(worst_speed, float(np.abs(p.vel[: p.n][body] - spun).max()))
            if s.time >= 0.6 * t_unit:
                fy = sum(s.body_force()[1::2])
                cl.append(fy / (0.5 * case.rho0 * case.velocity**2 * case.diameter))
        return float(np.mean(cl)), worst_place, worst_speed, np.abs(p.vel[: p.n][p.body[: p.n]]).max()

    cl_spun, place, speed, after = lifts(0.3)
    assert place == 0.0 and speed < 1e-12 and after == 0.0
    cl_still = lifts(0.0)[0]
    assert abs(cl_still) < 0.05 and cl_spun < -0.15, (cl_spun, cl_still)
