"""The channel scene: plane Poiseuille flow between its walls, its geometry and the errors of a bad one, the
pressure probes, and the stream's hashes left as they were."""
import numpy as np
import pytest

from sphstudy import cli, store
from sphstudy.config import ConfigError, derive, validate
from sphstudy.registry import BOUNDARY, FLUID, INFLOW, OUTFLOW
from sphstudy.run import cylinder_run, run_case
from sphstudy.schemes import BUNDLES
from sphstudy.solver.probes import linear_probe, shepard_probe

MODERN = {k: v for k, v in BUNDLES["modern"].items() if k != "numerics"} | {
    "numerics": dict(BUNDLES["modern"]["numerics"])}


def test_channel_layout_walls_buffers_and_profile():
    case = derive({"scene": "channel", "resolution": 10, "channel": {"length": 6.0, "height": 3.0, "x": 2.0,
                                                                      "y": 1.4}})
    run = cylinder_run(case)
    p = run.scene.particles
    n = p.n
    kind, pos, vel = p.kind[:n], p.pos[:n], p.vel[:n]
    walls = (kind == BOUNDARY) & ~p.body[:n]
    assert np.all((pos[walls, 1] < 0) | (pos[walls, 1] > 3.0))
    assert np.allclose(np.abs(p.normal[:n][walls, 1]), 1.0) and np.allclose(p.depth[:n][walls] % 0.1, 0.05)
    fluid = kind == FLUID
    assert pos[fluid, 1].min() > 0 and pos[fluid, 1].max() < 3.0
    # plane Poiseuille flow with mean U everywhere at the impulsive start
    s = pos[fluid, 1] / 3.0
    np.testing.assert_allclose(vel[fluid, 0], 6 * s * (1 - s), rtol=1e-12)
    assert vel[fluid, 0].max() == pytest.approx(1.5, rel=0.01)
    b = case.buffer_width
    assert np.all(pos[kind == INFLOW, 0] < b) and np.all(pos[kind == OUTFLOW, 0] >= b + 6.0 - 1e-9)
    cx, cy = run.scene.body()[0]
    assert (cx, cy) == pytest.approx((b + 2.0, 1.4))
    assert p.body[:n].sum() == run.scene.n_body > 0


@pytest.mark.parametrize("channel,parameter", [
    ({"y": 0.6}, "channel.y"), ({"y": 3.9}, "channel.y"), ({"x": 0.3}, "channel.x"), ({"x": 21.9}, "channel.x"),
    ({"height": 0.5}, "channel.height"), ({"profile": "cubic"}, "channel.profile"), ({"length": -1}, "channel.length"),
    ({"cylinder": "maybe"}, "channel.cylinder"),
])
def test_a_cylinder_outside_the_channel_is_refused_before_any_compute(channel, parameter, tmp_path, capsys):
    with pytest.raises(ConfigError) as exc:
        validate({"scene": "channel", "channel": channel})
    assert exc.value.parameter == parameter
    args = ["scene=channel", *(f"channel.{k}={v}" for k, v in channel.items()), f"output={tmp_path / 'out'}"]
    with pytest.raises(SystemExit) as stop:
        cli.main(args)
    assert stop.value.code == 2 and f"{parameter}=" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("probes", [[[1.0]], [[0.0, "a"]], [1.0, 2.0], [[0.0, float("inf")]]])
def test_bad_probes_are_refused(probes):
    with pytest.raises(ConfigError) as exc:
        validate({"probes": probes})
    assert exc.value.parameter == "probes"


def test_the_streams_hash_ignores_the_channel_and_the_channels_ignores_the_stream():
    stream = validate({"re": 40.0})
    assert store.config_hash(stream) == store.config_hash(validate({"re": 40.0, "channel": {"height": 5.0}}))
    channel = validate({"scene": "channel"})
    assert store.config_hash(channel) == store.config_hash(validate({"scene": "channel", "side": 16.0}))
    assert store.config_hash(channel) != store.config_hash(validate({"scene": "channel", "channel": {"y": 2.05}}))
    assert store.config_hash(stream) != store.config_hash(validate({"re": 40.0, "probes": [[0.0, 1.0]]}))


def test_shepard_probe_is_exact_for_constant_fields_and_close_for_linear_ones():
    """A constant field is read exactly even where the support is half empty (the Shepard normalisation);
    a linear pressure field, inside the lattice, to second order in the spacing."""
    dx = 0.05
    g = (np.arange(40) + 0.5) * dx
    gx, gy = np.meshgrid(g, g, indexing="ij")
    pos = np.c_[gx.ravel(), gy.ravel()]
    n = len(pos)
    kind = np.full(n, FLUID, dtype=np.int8)
    mass = np.full(n, dx * dx)
    vel = np.tile([0.7, -0.2], (n, 1))
    cs, rho0 = 10.0, 1.0
    # linear EOS (code 1): P = cs^2 (rho - rho0); rho linear in x makes P linear in x
    rho = rho0 + 0.01 * pos[:, 0]
    points = np.array([[0.0, 1.0], [1.0, 0.0], [1.013, 0.987], [0.52, 1.31]])
    out = shepard_probe(points, pos, vel, rho, mass, kind, n, 3, 1.1 * dx, 3.3 * dx, 1, rho0, cs, 0.0)
    np.testing.assert_allclose(out[:, 1:], np.tile([0.7, -0.2], (4, 1)), rtol=1e-12)
    expected = cs**2 * 0.01 * points[:, 0]
    np.testing.assert_allclose(out[2:, 0], expected[2:], rtol=2e-3)
    assert np.isnan(shepard_probe(np.array([[5.0, 5.0]]), pos, vel, rho, mass, kind, n, 3, 1.1 * dx, 3.3 * dx,
                                  1, rho0, cs, 0.0)).all()


def test_the_linear_probe_reads_a_linear_field_exactly_on_a_surface_where_the_shepard_one_is_off():
    """A linear pressure and velocity field on the fluid side of a straight surface (x > 0, the support half
    empty at x = 0): the moving-least-squares probe reads every field at the surface to round-off, the Shepard
    probe reads the mean over the fluid's half, off by the gradient times about a third of the support; inside
    the fluid the two agree; a point with no fluid near is NaN for both."""
    dx = 0.05
    g = (np.arange(-20, 21) + 0.5) * dx
    gx, gy = np.meshgrid(g, g, indexing="ij")
    pos = np.c_[gx.ravel(), gy.ravel()]
    pos = pos[pos[:, 0] > 0]
    n = len(pos)
    kind = np.full(n, FLUID, dtype=np.int8)
    mass = np.full(n, dx * dx)
    cs, rho0, h = 10.0, 1.0, 1.3 * dx
    p = 0.3 + 2.0 * pos[:, 0] - 1.0 * pos[:, 1]
    rho = rho0 + p / cs**2  # linear EOS (code 1)
    vel = np.c_[3.0 * pos[:, 0], 0.5 + pos[:, 1]]
    points = np.array([[0.0, 0.1], [0.0, -0.2], [0.4, 0.1]])
    exact = np.c_[0.3 + 2.0 * points[:, 0] - points[:, 1], 3.0 * points[:, 0], 0.5 + points[:, 1]]
    args = (pos, vel, rho, mass, kind, n, 3, h, 3 * h, 1, rho0, cs, 0.0)
    np.testing.assert_allclose(linear_probe(points, *args), exact, rtol=0, atol=1e-12)
    shepard = shepard_probe(points, *args)
    assert np.all(shepard[:2, 0] - exact[:2, 0] > 0.2 * 2.0 * h) and np.all(shepard[:2, 1] > 0.2 * 3.0 * h)
    np.testing.assert_allclose(shepard[2], exact[2], rtol=0, atol=5e-4)  # the volumes m / rho vary a little
    assert np.isnan(linear_probe(np.array([[-1.0, 0.0]]), *args)).all()


def test_probes_are_recorded_and_dp_is_their_difference():
    result = run_case(derive({"scene": "channel", "resolution": 8, "t_end": 0.3, "channel": {"length": 5.0},
                              "probes": [[-0.6, 0.0], [0.6, 0.0], [0.0, 1.2]]}))
    s = result.series
    for key in ("p_probe0", "u_probe1", "v_probe2", "dp_probes", "p_probe2_linear", "dp_probes_linear"):
        assert key in s and len(s[key]) == len(s["t"]) and np.isfinite(s[key][1:]).all()
    np.testing.assert_allclose(s["dp_probes"], s["p_probe0"] - s["p_probe1"], rtol=1e-12)
    np.testing.assert_allclose(s["dp_probes_linear"], s["p_probe0_linear"] - s["p_probe1_linear"], rtol=1e-12)
    assert s["u_probe2"][-1] > 1.0  # beside the cylinder the stream is faster than its mean


def poiseuille_profile_errors(run, case, length: float, height: float, t0: float, t1: float) -> np.ndarray:
    """Run ``run`` to t* t1 and, per quarter of the channel's fluid ``length``, the largest departure (over 10
    bins across the ``height``) of the fluid's u averaged every 0.25 t* from t* t0 from 6 U y (H - y) / H^2, over
    the maximum 1.5 U."""
    b = case.buffer_layers * case.dx  # the inflow's threshold
    bins_y, quarters = 10, 4
    total, count, exact = (np.zeros((quarters, bins_y)) for _ in range(3))
    t = t0
    run.run_to(t, case.numerics["sample_every"], [])
    while t < t1 - 1e-9:
        t += 0.25
        run.run_to(t, case.numerics["sample_every"], [])
        p = run.scene.particles
        fluid = p.kind[: p.n] == FLUID
        x, y, u = p.pos[: p.n][fluid, 0], p.pos[: p.n][fluid, 1], p.vel[: p.n][fluid, 0]
        q = np.clip(((x - b) / (length / quarters)).astype(int), 0, quarters - 1)
        j = np.clip((y / height * bins_y).astype(int), 0, bins_y - 1)
        np.add.at(total, (q, j), u)
        np.add.at(count, (q, j), 1)
        np.add.at(exact, (q, j), 6 * y / height * (1 - y / height))
    return (np.abs(total / count - exact / count)).max(axis=1) / 1.5


def test_plane_poiseuille_flow_holds_along_the_whole_channel():
    """scheme=modern, no cylinder, parabolic inflow, 30 particles across (H = 2 D at D/dx 15), Re 20: the
    velocity profile averaged over t* 6-12, in each quarter of the channel's length, within 1 % (of the
    maximum) of 6 U y (H - y) / H^2; the mass flux in equals the flux out within 0.5 %; the fluid count
    holds within 0.5 %."""
    height = 2.0
    case = derive({"scene": "channel", "resolution": 15, "re": 20.0, "t_end": 12.0, **MODERN,
                   "channel": {"length": 2 * height, "height": height, "cylinder": False}})
    run = cylinder_run(case)
    error = poiseuille_profile_errors(run, case, 2 * height, height, 6.0, 12.0)
    assert error.max() < 0.01, error
    s = {k: np.asarray(v) for k, v in run.series.items()}
    late = s["t"] > 6.0
    flux_in, flux_out = s["mass_flux_in"][late].mean(), s["mass_flux_out"][late].mean()
    assert flux_in == pytest.approx(flux_out, rel=0.005)
    assert flux_in == pytest.approx(case.rho0 * case.velocity * case.width, rel=0.01)
    assert abs(s["n_fluid"][-1] / s["n_fluid"][1] - 1) < 0.005


def test_fluid_rings_start_the_fluid_the_same_next_to_the_body_at_every_resolution():
    """numerics.fluid_start=rings: the fluid's nearest points to the rear surface point sit at the same distance,
    in spacings, at an odd and an even D/dx, where on the lattice they do not (0.5 dx at D/dx 11, 0.71 dx at
    12: the lattice puts a column on the surface point at odd D/dx); no fluid starts within 0.5 dx of the
    surface; the rings hold the mass of their annulus."""
    from _start import nearest_to_rear

    from sphstudy.scene import fluid_rings

    lattice = [nearest_to_rear(res, "lattice")[0] for res in (11, 12)]
    assert abs(lattice[0] - lattice[1]) > 0.15
    (odd, gap_odd), (even, gap_even) = nearest_to_rear(11, "rings"), nearest_to_rear(12, "rings")
    assert abs(odd - even) < 0.02
    assert min(gap_odd, gap_even) == pytest.approx(0.5)
    case = derive({"scene": "channel", "resolution": 12, "alpha": 1.3})
    _, mass = fluid_rings(case.center, case.radius, case.dx, case.body_layers, case.rho0)
    outer = case.radius + case.body_layers * case.dx
    assert mass.sum() == pytest.approx(case.rho0 * np.pi * (outer**2 - case.radius**2), rel=1e-12)
