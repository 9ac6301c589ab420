"""What a run will cost: the particle count estimated before any compute is the scene's, and the cost the run
measures on its first steps foretells its particle-steps and wall time."""
import numpy as np
import pytest

from sphstudy import cli
from sphstudy.config import derive, validate
from sphstudy.cost import MAX_T_END, check_bounds, memory_estimate, particle_estimate
from sphstudy.registry import KERNELS
from sphstudy.run import cylinder_run, run_case
from sphstudy.solver.kernels import SUPPORT


def support_over_dx(config):
    return float(SUPPORT[KERNELS.code(config["kernel"])]) * config["alpha"]


@pytest.mark.parametrize("config", [
    {"resolution": 10}, {"resolution": 13, "domain": "rectangle", "side": 10.0}, {"resolution": 8, "alpha": 1.5},
    {"scene": "channel", "resolution": 8}, {"scene": "channel", "resolution": 10, "kernel": "wendland"},
])
def test_the_estimated_particle_count_is_the_scenes_within_3_percent(config):
    case = derive(config)
    built = cylinder_run(case).backend.n
    estimate = particle_estimate(validate(config), support_over_dx(case.config))
    assert estimate == pytest.approx(built, rel=0.03), (estimate, built)


def test_the_bounds_refuse_with_the_parameter_named():
    class Refused(Exception):
        pass

    def error(key, value, allowed):
        return Refused(key, value, allowed)

    config = validate({"resolution": 12})
    check_bounds(config, support_over_dx(config), error)  # the default run passes
    with pytest.raises(Refused) as exc:
        check_bounds({**config, "t_end": MAX_T_END * 1.01}, support_over_dx(config), error)
    assert exc.value.args[0] == "t_end"
    with pytest.raises(Refused) as exc:
        check_bounds({**config, "resolution": 10**6}, support_over_dx(config), error)
    assert exc.value.args[0] == "resolution" and "GiB" in exc.value.args[2]
    assert memory_estimate(2 * 10**6) > memory_estimate(10**6)


def test_the_measured_cost_foretells_the_particle_steps_of_the_run(capsys):
    case = derive({"resolution": 8, "t_end": 1.5, "steady": {"enabled": False}})
    result = run_case(case)
    cost = result.cost
    assert cost["particles"] == pytest.approx(result.n_particles, rel=0.05)  # the buffers add and remove some
    # the time step of the first steps holds for the rest (CFL-limited, the flow near U): within 5 %
    assert cost["particle_steps"] == pytest.approx(result.particle_steps, rel=0.05)
    assert cost["rate"] > 0 and np.isfinite(cost["wall_s"])
    assert "sphstudy: cost:" in capsys.readouterr().out


def test_a_run_to_t_end_1e300_is_refused_before_any_folder(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["t_end=1e300", f"output={tmp_path / 'out'}"])
    assert exc.value.code == 2 and "t_end=1e+300 is not allowed" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("levels", [1, 2])
def test_the_memory_bound_holds_the_weights_the_shifts_mean_keeps(levels):
    """The modern bundle (the shift less its mean) keeps a weight and an index per neighbour slot: the bound's
    bytes per particle above the plain step's hold what a run's first steps keep, one lattice or two levels."""
    from test_refinement import refined_case

    from sphstudy.cost import BYTES_PER_PARTICLE, bytes_per_particle

    case = refined_case(refinement={"levels": levels}, t_end=0.01, steady={"enabled": False})
    run = cylinder_run(case)
    run.run_to(0.01, case.numerics["sample_every"], [])
    kept = run.backend.solver._kept
    extra = bytes_per_particle(case.config, case.support / case.dx) - BYTES_PER_PARTICLE
    assert kept.w.shape[1] > 0 and kept.w.nbytes + kept.b.nbytes <= extra * run.backend.n
    assert bytes_per_particle({**case.config, "numerics": {"shift_mean": "kept"}}, 3.3) == BYTES_PER_PARTICLE
