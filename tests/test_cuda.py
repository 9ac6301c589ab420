"""backend=cuda against backend=numba.

Without a GPU these run in numba's CUDA simulator (tests/conftest.py sets NUMBA_ENABLE_CUDASIM=1): the same
kernels, executed on the CPU, so the device code's logic is checked on every machine.  With SPHSTUDY_GPU=1 on a
GPU machine the same tests run on the device, and the ``gpu`` tests (``-m gpu``) add the larger checks.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sphstudy.bench import make_solver
from sphstudy.config import ConfigError, derive, validate
from sphstudy.registry import DEAD, EOS, KERNELS, VISCOSITIES
from sphstudy.run import cylinder_run, run_case
from sphstudy.schemes import BUNDLES
from sphstudy.solver.backend import Backend, NumbaBackend
from sphstudy.solver.cuda.backend import CudaBackend
from sphstudy.solver.cuda.cells import SIMULATED
from sphstudy.solver.numba.core import Particles, Solver

#: the smallest cylinder case the validation allows (196 particles; Wendland C2, whose support of 2 h keeps
#: the simulator's neighbour loops short)
SMALL = {"re": 20.0, "resolution": 4, "side": 3.6, "kernel": "wendland"}
MODERN = {**{k: v for k, v in BUNDLES["modern"].items() if k != "numerics"},
          "numerics": dict(BUNDLES["modern"]["numerics"])}


def relative(a, b) -> float:
    """max |a - b| / max |a|: the error relative to the field's scale (a sum that nearly cancels has no
    meaningful relative error of its own)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.max(np.abs(a))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(b)))


def box_pair(kernel: str, viscosity: str = "morris", eos: str = "background", scheme: str = "paper"):
    """A numba Solver and a CudaBackend on the same jittered periodic box (sphstudy.bench.make_solver)."""
    sol = make_solver(kernel, 144, scheme=scheme)
    settings = dataclasses.replace(sol.settings, viscosity=viscosity, eos=eos)
    sol = Solver(settings, sol.box, sol.p)
    p = sol.p
    twin = Particles(pos=p.pos.copy(), vel=p.vel.copy(), rho=p.rho.copy(), mass=p.mass.copy(), kind=p.kind.copy())
    return sol, CudaBackend(settings, sol.box, twin)


def device(gpu: CudaBackend, name: str) -> np.ndarray:
    return getattr(gpu.d, name).copy_to_host()[: gpu.n]


@pytest.mark.parametrize("kernel", KERNELS.names)
@pytest.mark.parametrize("viscosity", VISCOSITIES.names)
def test_the_right_hand_side_in_a_periodic_box_agrees(kernel, viscosity):
    sol, gpu = box_pair(kernel, viscosity)
    sol.compute_rhs()
    gpu.compute_rhs()
    for name in ("acc_p", "acc_v", "drho", "min_r2"):
        assert relative(getattr(sol, name)[: sol.p.n], device(gpu, name)) < 1e-12, name


@pytest.mark.parametrize("eos", EOS.names)
def test_every_equation_of_state_and_the_density_pass_agree(eos):
    """The kick-drift-kick density pass with the renormalised delta-SPH term (its gradients included)."""
    sol, gpu = box_pair("quintic", "morris", eos, scheme="modern")
    for engine in (sol, gpu):
        engine.compute_rhs()
        engine.continuity()
        engine.continuity()  # the second pass reads the gradients the first wrote
    for name in ("acc_p", "drho", "grad_rho"):
        assert relative(getattr(sol, name)[: sol.p.n], device(gpu, name)) < 1e-12, name


def cylinder_pair(cfg: dict):
    numba_run = cylinder_run(derive({**SMALL, **cfg}))
    cuda_run = cylinder_run(derive({**SMALL, **cfg, "backend": "cuda"}))
    return numba_run.backend, cuda_run.backend


@pytest.mark.parametrize("cfg", [{}, {"wall": "adami"}, {"numerics": {"body_density": "fluid_average"}}],
                         ids=["paper-wall", "adami-wall", "fluid-average-wall"])
def test_the_right_hand_side_of_a_cylinder_agrees(cfg):
    cpu, gpu = cylinder_pair(cfg)
    assert isinstance(gpu, Backend)
    cpu.solver.compute_rhs()
    gpu.compute_rhs()
    for name in ("acc_p", "acc_v", "drho", "acc_uniform"):
        assert relative(getattr(cpu.solver, name)[: cpu.n], device(gpu, name)) < 1e-12, name
    assert relative(cpu.particles.rho[: cpu.n], device(gpu, "rho")) < 1e-12  # the Adami wall's density
    assert relative(cpu.body_sums(), gpu.body_sums()) < 1e-12


def histories(cfg: dict, t_end: float):
    out = [run_case(derive({**SMALL, **cfg, "t_end": t_end, "backend": name})) for name in ("numba", "cuda")]
    assert out[0].steps == out[1].steps
    return out


#: without the shift: its rules switch where a buffer particle enters a support or a shift's sign turns, and there
#: the last bits pick a side, so with it the two engines part at round-off's pace times those switches
NO_SHIFT = {**MODERN, "regularisation": "none", "beta": 0.07}
VARIANTS = {"paper": {}, "modern": pytest.param(NO_SHIFT, marks=pytest.mark.slow),  # the next one has each piece
            "modern, buffers keeping their volume": {
                **NO_SHIFT, "numerics": dict(MODERN["numerics"], buffer_mass="volume")}}
SHIFTED = {"modern with the shift": {**MODERN, "regularisation": "shift"},
           "modern, the shift with the Taylor correction, none into walls": {
               **MODERN, "regularisation": "shift",
               "numerics": dict(MODERN["numerics"], shift_correction="taylor", shift_wall="no_inward",
                                shift_mean="kept")},
           "paper with the shift": {"regularisation": "shift"},
           "modern, the shift less its mean": {
               **MODERN, "regularisation": "shift", "numerics": dict(MODERN["numerics"], shift_mean="removed")}}


@pytest.mark.parametrize("cfg", list(VARIANTS.values()), ids=list(VARIANTS))
def test_the_drag_history_of_a_cylinder_agrees_over_two_hundred_steps(cfg):
    """Buffers, the summation filter (paper) or the Adami wall, characteristic buffers (with their mass fixed
    or following their density), delta-SPH, the ramp and kick-drift-kick (modern): every piece of the step,
    over t* 1.4 (204 and 227 steps)."""
    cpu, gpu = histories(cfg, 1.4)
    assert cpu.steps > 200
    scale = np.max(np.abs(cpu.series["cd"]))
    for key in ("cd", "cd_pressure", "cd_viscous", "cl"):
        assert np.max(np.abs(np.subtract(cpu.series[key], gpu.series[key]))) < 1e-9 * scale, key
    for key in ("max_density_error", "n_fluid", "kinetic_energy", "penetration", "dt", "mass_flux_out"):
        np.testing.assert_allclose(gpu.series[key], cpu.series[key], rtol=1e-9, err_msg=key)


@pytest.mark.parametrize("scheme", list(SHIFTED))
def test_the_shift_agrees_step_for_step(scheme):
    """regularisation=shift in kick-drift-kick's drift (plain, and with the Taylor correction and the
    wall rule) and after modified Verlet's update: positions and densities agree to round-off over 30 steps."""
    runs = [cylinder_run(derive({**SMALL, **SHIFTED[scheme], "t_end": 1.4, "backend": name}))
            for name in ("numba", "cuda")]
    for _ in range(30):
        for run in runs:
            run.advance()
    cpu, gpu = runs[0].backend.particles, runs[1].backend
    # 1e-11: a fresh compile of the numba step and a cached one part in the last bits (sphstudy.solver.numba.step),
    # 2e-13 over these 30 steps; the device agrees with either to about 2e-12
    assert np.abs(device(gpu, "pos") - cpu.pos[: cpu.n]).max() < 1e-11
    assert np.abs(device(gpu, "rho") - cpu.rho[: cpu.n]).max() < 1e-11


@pytest.mark.slow
def test_the_shifted_drag_history_agrees_over_two_hundred_steps():
    """The modern scheme with the shift over t* 1.4 (227 steps): the drag to 1e-4 of its scale (measured 1.4e-5; the
    switches of the shift's rules, where a buffer particle enters a support, amplify the last bits' differences,
    1e-15 at step 30)."""
    cpu, gpu = histories(SHIFTED["modern with the shift"], 1.4)
    scale = np.max(np.abs(cpu.series["cd"]))
    assert np.max(np.abs(np.subtract(cpu.series["cd"], gpu.series["cd"]))) < 1e-4 * scale


@pytest.mark.parametrize("regularisation", [pytest.param("none", marks=pytest.mark.slow), "shift"])
def test_the_channel_scene_with_probes_agrees(regularisation):
    """Parabolic inflow between Adami walls, the characteristic outlet across a profile, and the probes; with the
    shift beside walls and buffers."""
    channel = {"scene": "channel", "channel": {"length": 4.0, "height": 2.2, "x": 1.3, "y": 1.05},
               "probes": [[-0.75, 0.0], [0.75, 0.0]], "regularisation": regularisation}
    cpu, gpu = histories({**MODERN, **channel}, 0.4)
    scale = np.max(np.abs(cpu.series["cd"]))
    for key in ("cd", "cl", "dp_probes"):
        assert np.max(np.abs(np.subtract(cpu.series[key], gpu.series[key]))) < 1e-9 * scale, key


def test_compaction_and_growth_keep_the_rows_as_the_numba_backend_does():
    cpu, gpu = cylinder_pair(MODERN)
    dead = np.arange(5, cpu.n, 7)
    cpu.particles.kind[dead] = DEAD
    state = gpu.state()
    state["kind"][dead] = DEAD
    gpu.restore(state)
    assert gpu.dead_count() == cpu.dead_count() == len(dead)
    cpu.compact()
    gpu.compact()
    gpu.ensure_room(3 * gpu.n)
    assert gpu.capacity >= 4 * gpu.n and gpu.n == cpu.n
    a, b = cpu.state(), gpu.state()
    for key in a:
        np.testing.assert_array_equal(np.asarray(a[key]), np.asarray(b[key]), err_msg=key)
    cpu.step()
    gpu.step()
    assert relative(cpu.body_sums(), gpu.body_sums()) < 1e-12


def test_a_checkpoint_of_either_backend_resumes_on_the_other():
    cpu, gpu = cylinder_pair(MODERN)
    for _ in range(5):
        gpu.step()
    cpu.restore(gpu.state())
    for _ in range(5):
        cpu.step()
        gpu.step()
    assert relative(cpu.body_sums(), gpu.body_sums()) < 1e-12
    fresh = cylinder_pair(MODERN)[1]
    fresh.restore(cpu.state())
    fresh.step()
    cpu.step()
    assert relative(cpu.body_sums(), fresh.body_sums()) < 1e-12


def test_the_diagnostics_snapshot_and_probes_agree():
    cpu, gpu = cylinder_pair({})
    for _ in range(10):
        cpu.step()
        gpu.step()
    case = derive(SMALL)
    center, radius = case.center, case.radius
    a = cpu.fluid_diagnostics(1.0, center, radius, 0.01)
    b = gpu.fluid_diagnostics(1.0, center, radius, 0.01)
    for key in a:
        assert b[key] == pytest.approx(a[key], rel=1e-12), key
    points = np.asarray(center) + np.array([[-0.8, 0.0], [0.8, 0.0], [0.0, 0.7], [-9.0, 0.0]])
    np.testing.assert_allclose(gpu.probe_values(points), cpu.probe_values(points), rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(gpu.probe_values(points, linear=True), cpu.probe_values(points, linear=True),
                               rtol=1e-10, atol=1e-13)
    snap_a, snap_b = cpu.snapshot_fields(), gpu.snapshot_fields()
    np.testing.assert_array_equal(snap_a["kind"], snap_b["kind"])
    for key in ("pos", "vel", "rho"):
        assert relative(snap_a[key], snap_b[key]) < 1e-12, key


def test_float32_storage_keeps_the_drag_within_half_a_percent():
    """numerics.precision=float32 stores the device arrays in single precision."""
    cfg = {**SMALL, "t_end": 0.7}
    ref = run_case(derive(cfg))
    low = run_case(derive({**cfg, "backend": "cuda", "numerics": {"precision": "float32"}}))
    n = min(len(ref.series["cd"]), len(low.series["cd"]))
    late = np.asarray(ref.series["t"])[:n] > 0.3
    cd_ref, cd_low = np.asarray(ref.series["cd"])[:n][late], np.asarray(low.series["cd"])[:n][late]
    assert np.max(np.abs(cd_low - cd_ref)) < 5e-3 * np.max(np.abs(cd_ref))
    assert np.max(np.abs(cd_low - cd_ref)) > 0.0  # it did store in single precision


def test_the_config_refuses_what_the_device_step_lacks_before_any_compute(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match="numerics.shifting"):
        validate({"backend": "cuda", "numerics": {"shifting": "fickian"}})
    with pytest.raises(ConfigError, match="numerics.precision"):
        validate({"numerics": {"precision": "float16"}})
    import sphstudy.solver.cuda.backend as cb
    from sphstudy.job import execute

    monkeypatch.setattr(cb, "available", lambda: False)
    with pytest.raises(ConfigError, match="backend=cuda finds no CUDA GPU"):
        execute({**SMALL, "backend": "cuda", "output": str(tmp_path)})
    assert not any(tmp_path.iterdir())


def test_the_numba_backend_stays_the_default():
    assert derive({}).config["backend"] == "numba"
    assert isinstance(cylinder_run(derive(SMALL)).backend, NumbaBackend)


@pytest.mark.gpu
@pytest.mark.skipif(SIMULATED, reason="needs a real GPU (SPHSTUDY_GPU=1 on a machine with one)")
def test_the_base_case_agrees_on_the_gpu_for_a_thousand_steps():
    base = {"re": 60.0, "resolution": 30}
    cpu, gpu = (cylinder_run(derive({**base, "backend": name})).backend for name in ("numba", "cuda"))
    for _ in range(1000):
        cpu.step()
        gpu.step()
    assert relative(cpu.body_sums()[:4], gpu.body_sums()[:4]) < 1e-9


@pytest.mark.gpu
@pytest.mark.skipif(SIMULATED, reason="needs a real GPU (SPHSTUDY_GPU=1 on a machine with one)")
def test_the_base_case_drag_in_float32_on_the_gpu():
    base = {"re": 60.0, "resolution": 30, "t_end": 5.0, "backend": "cuda"}
    ref = run_case(derive(base))
    low = run_case(derive({**base, "numerics": {"precision": "float32"}}))
    late = np.asarray(ref.series["t"]) > 2.0
    n = min(len(ref.series["cd"]), len(low.series["cd"]))
    cd_ref = np.asarray(ref.series["cd"])[:n][late[:n]]
    cd_low = np.asarray(low.series["cd"])[:n][late[:n]]
    assert abs(cd_low.mean() / cd_ref.mean() - 1.0) < 5e-3


def test_the_gpu_benchmark_prints_a_row_per_kernel_scheme_and_precision(capsys):
    from sphstudy.bench import main

    assert main(["--backend", "cuda", "--sizes", "400", "--kernels", "wendland", "--schemes", "paper", "modern",
                 "--steps", "1", "--repeat", "1", "--json"]) == 0
    import json

    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.startswith("{")]
    assert [(r["scheme"], r["precision"]) for r in rows] == [("paper", "float64"), ("paper", "float32"),
                                                           ("modern", "float64"), ("modern", "float32")]
    assert all(r["rate"] > 0 and 0 <= r["transfer_share"] < 1 and r["N"] == 400 for r in rows)


def test_the_start_push_agrees():
    """numerics.perturb_amplitude on the device: the uniform cross-stream body force of the push (set through the
    backend's body acceleration each step) moves both engines' lift alike over the push and after it."""
    pushed = {"numerics": {**NO_SHIFT["numerics"], "perturb_amplitude": 0.2, "perturb_start": 0.05,
                           "perturb_time": 0.2}}
    cpu, gpu = histories({**NO_SHIFT, **pushed}, 0.3)
    assert np.abs(cpu.series["cl"]).max() > 0.05  # the push shows in the lift
    scale = np.max(np.abs(cpu.series["cl"]))
    assert np.max(np.abs(np.subtract(cpu.series["cl"], gpu.series["cl"]))) < 1e-9 * scale
