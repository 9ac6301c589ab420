"""numerics.start_from: a run started from another run's last fields (sphstudy.warmstart): the interpolation is
exact for a uniform field and first-order close for a linear one, sees across a periodic axis, and a warm run
starts at its source's last t* with its source's flow on its own particles; a bad source is refused before
anything is written."""
import numpy as np
import pytest

from sphstudy import cli, runfile, store
from sphstudy.config import ConfigError, validate
from sphstudy.registry import FLUID
from sphstudy.schemes import BUNDLES
from sphstudy.warmstart import final_fields, shepard_interpolate, with_periodic_images

NUMERICS = dict(BUNDLES["modern"]["numerics"])
TINY = dict({k: v for k, v in BUNDLES["modern"].items() if k != "numerics"}, resolution=6, side=5.0, re=20.0,
            t_end=0.6, steady={"enabled": False}, numerics=NUMERICS)


def _lattice(dx, length=2.0):
    x = np.arange(0.5 * dx, length, dx)
    gx, gy = np.meshgrid(x, x, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def test_the_interpolation_keeps_a_uniform_field_and_follows_a_linear_one():
    dx = 0.1
    src = _lattice(dx)
    rng = np.random.default_rng(3)
    points = 0.5 + rng.random((200, 2))  # inside, away from the edges
    uniform = shepard_interpolate(src, np.full((len(src), 2), [1.5, -0.25]), points)
    np.testing.assert_allclose(uniform, np.tile([1.5, -0.25], (200, 1)), rtol=0, atol=1e-14)
    linear = lambda p: 2.0 + 3.0 * p[:, 0] - p[:, 1]  # noqa: E731
    got = shepard_interpolate(src, linear(src), points)
    error = np.abs(got - linear(points))
    assert error.max() < 0.5 * dx * np.hypot(3.0, 1.0)  # Shepard is first order off a symmetric stencil
    assert error.max() > 0.0
    # a finer source halves the error
    fine = _lattice(dx / 2)
    assert np.abs(shepard_interpolate(fine, linear(fine), points) - linear(points)).max() < 0.7 * error.max()


def test_a_periodic_axis_lends_its_images():
    dx = 0.1
    src = _lattice(dx)
    values = np.where(src[:, 1] < 0.3, 1.0, 0.0)  # a band along the lower edge
    pos, vals = with_periodic_images(src, values, (0.0, 0.0), (2.0, 2.0), (False, True), reach=0.5)
    top = np.array([[1.0, 1.99]])  # next to the upper edge, whose neighbours across it lie in the band
    assert shepard_interpolate(pos, vals, top)[0] > 0.3
    assert shepard_interpolate(src, values, top)[0] == 0.0


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    out = tmp_path_factory.mktemp("warm")
    info = cli.execute({**TINY, "output": str(out), "progress": False})
    return out, info["hash"]


def test_a_warm_run_starts_at_its_source_end_with_its_flow(source):
    out, digest = source
    fields = final_fields(out / "runs" / digest / store.SNAPSHOT_FILE)
    info = cli.execute({**TINY, "resolution": 8, "t_end": 0.9, "numerics": dict(NUMERICS, start_from=digest),
                        "output": str(out), "progress": False})
    assert info["status"] == "ok" and info["hash"] != digest
    ds = runfile.open_run(out / "runs" / info["hash"] / "run.nc")
    t = ds["t"].values
    assert t[0] > fields["t"] and t[0] - fields["t"] < 0.06  # the first sample is a step's, on the source's grid
    assert abs(t[-1] - 0.9) < 0.01
    assert np.isfinite(ds["cd"].values).all() and np.abs(ds["cd"].values).max() > 0.0
    # the state at the start: the source's mean streamwise velocity on the new particles
    from sphstudy.config import derive
    from sphstudy.run import cylinder_run
    from sphstudy.warmstart import warm_start

    run = cylinder_run(derive({**TINY, "resolution": 8, "t_end": 0.9, "numerics": dict(NUMERICS, start_from=digest)}))
    assert warm_start(run, out) == pytest.approx(fields["t"])
    p = run.backend.particles
    fluid = p.kind[: p.n] == FLUID
    source_fluid = fields["kind"] == FLUID
    assert run.backend.time == pytest.approx(fields["t"])
    assert p.vel[: p.n][fluid, 0].mean() == pytest.approx(fields["vel"][source_fluid, 0].mean(), rel=0.03)


@pytest.mark.parametrize("numerics, extra, words", [
    ({"start_from": "abc"}, {}, "12-hex-digit"),
    ({"start_from": "0123456789ab"}, {}, "finished run"),
    (None, {"re": 40.0}, "same flow: its re"),
    (None, {"t_end": 0.3}, "ends before t_end"),
])
def test_a_bad_source_is_refused_before_anything_is_written(source, tmp_path, numerics, extra, words):
    out, digest = source
    before = sorted(p.name for p in (out / "runs").iterdir())
    job = {**TINY, **extra, "numerics": dict(NUMERICS, **(numerics or {"start_from": digest})), "output": str(out),
           "progress": False}
    with pytest.raises(ConfigError, match="numerics.start_from") as err:
        cli.execute(job)
    assert words in str(err.value)
    assert sorted(p.name for p in (out / "runs").iterdir()) == before
    with pytest.raises(ConfigError, match="numerics.start_from"):
        validate({"backend": "cuda", "numerics": {"start_from": digest}})
