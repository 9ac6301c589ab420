"""A 4-run sweep as typed on the command line: run folders, study dataset, idempotence, and the same
Cd series from the basic, dask and joblib launchers."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import sphstudy
from sphstudy import runfile, store

TINY = ["resolution=6", "side=5", "t_end=0.15", "steady.enabled=false"]
SWEEP = ["-m", "re=20,40", "alpha=1.1,1.2", *TINY]


def sphstudy_cli(*args, cwd, timeout=300, module="sphstudy"):
    p = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def cd_by_hash(out: Path) -> dict:
    return {f.parent.name: runfile.open_run(f)["cd"].values for f in sorted((out / "runs").glob("*/run.nc"))}


@pytest.fixture(scope="module")
def basic(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "results"
    log = sphstudy_cli(*SWEEP, f"output={out}", cwd=out.parent)
    return out, log


def test_sweep_writes_one_run_file_per_job_and_a_study(basic):
    out, log = basic
    files = sorted((out / "runs").glob("*/run.nc"))
    assert len(files) == 4 and all(store.is_current(f) for f in files)
    assert sum(line.startswith("sphstudy: ok ") for line in log.splitlines()) == 4, log
    assert not (out.parent / "outputs").exists() and not (out.parent / "multirun").exists()
    assert [p.name for p in (out / "sweeps").glob("*/multirun.yaml")]  # Hydra's record stays under output
    sphstudy_cli(str(out), cwd=out.parent, module="sphstudy.collect")
    ds = sphstudy.open_study(out / "study.nc")
    assert ds.sizes["run"] == 4
    assert sorted(set(ds["re"].values.tolist())) == [20.0, 40.0]
    assert sorted(set(ds["alpha"].values.tolist())) == [1.1, 1.2]
    assert set(ds["kernel"].values.tolist()) == {"quintic"}
    df = sphstudy.summary(ds)
    assert len(df.query("kernel == 'quintic' and re == 40")) == 2
    assert (df.status == "ok").all() and not df.stale.any()
    for key in ("cd", "cd_pressure", "cd_viscous", "t_stop", "wall_s"):
        assert np.isfinite(df[key].to_numpy(dtype=float)).all(), key
    assert (df.particle_steps > 0).all()


def test_sweep_cd_stays_in_its_regression_band(basic):
    """The last Cd and viscous Cd of each run against tests/data/regression.json (tolerance there)."""
    out, _ = basic
    reg = json.loads((Path(__file__).parent / "data" / "regression.json").read_text())
    assert reg["physics_version"] == store.PHYSICS_VERSION, "re-measure tests/data/regression.json"
    seen = set()
    for f in sorted((out / "runs").glob("*/run.nc")):
        ds = runfile.open_run(f)
        name = f"re={float(ds['re'].values):g} alpha={float(ds['alpha'].values):g}"
        want = reg["sweep"]["runs"][name]
        seen.add(name)
        assert ds.attrs["status"] == want["status"], name
        assert ds["cd"].values[-1] == pytest.approx(want["cd_last"], rel=reg["rel_tol"]), name
        assert ds["cd_viscous"].values[-1] == pytest.approx(want["cd_viscous_last"], rel=reg["rel_tol"]), name
    assert seen == set(reg["sweep"]["runs"])


def test_typing_it_again_computes_nothing(basic):
    out, _ = basic
    mtimes = {f: f.stat().st_mtime_ns for f in (out / "runs").glob("*/*")}
    log = sphstudy_cli(*SWEEP, f"output={out}", cwd=out.parent)
    assert sum(line.startswith("sphstudy: skip ") for line in log.splitlines()) == 4
    assert {f: f.stat().st_mtime_ns for f in (out / "runs").glob("*/*")} == mtimes


def progress_lines(log: str) -> list[str]:
    return [line for line in log.splitlines() if line.startswith("sphstudy: sweep ")]


def test_a_sweep_reports_its_progress_job_by_job(basic):
    """One line per finished job: k/N done, with an ETA until the last."""
    lines = progress_lines(basic[1])
    assert [line.split()[2] for line in lines] == ["1/4", "2/4", "3/4", "4/4"]
    assert all("ETA" in line for line in lines[:-1]) and "ETA" not in lines[-1]


def test_dask_launcher_gives_the_same_cd(basic, tmp_path):
    out, _ = basic
    dask_out = tmp_path / "results"
    log = sphstudy_cli(*SWEEP, f"output={dask_out}", "hydra/launcher=dask", "hydra.launcher.n_workers=2",
                       "hydra.launcher.threads_per_worker=1", cwd=tmp_path)
    assert [line.split()[2] for line in progress_lines(log)] == ["1/4", "2/4", "3/4", "4/4"]
    ref, got = cd_by_hash(out), cd_by_hash(dask_out)
    assert sorted(got) == sorted(ref)
    for key in ref:
        np.testing.assert_array_equal(got[key], ref[key])
    assert {int(runfile.read_summary(f)["threads"]) for f in (dask_out / "runs").glob("*/run.nc")} == {1}


def test_joblib_launcher_gives_the_same_cd(basic, tmp_path):
    out, _ = basic
    jl_out = tmp_path / "results"
    sphstudy_cli("-m", "re=20,40", "alpha=1.1", *TINY, f"output={jl_out}", "hydra/launcher=joblib",
                 "hydra.launcher.n_jobs=2", cwd=tmp_path)
    ref, got = cd_by_hash(out), cd_by_hash(jl_out)
    assert len(got) == 2
    for key in got:
        np.testing.assert_array_equal(got[key], ref[key])


def test_a_dask_sweep_places_backend_cuda_runs_on_workers_with_a_gpu(tmp_path):
    """Jobs that ask for a GPU run on workers that advertise one, each selecting its own (here numba's CUDA
    simulator, which tests/conftest.py turns on), and give the numba backend's drag."""
    small = ["kernel=wendland", "resolution=4", "side=3.6", "t_end=0.1", "steady.enabled=false"]
    ref_out, gpu_out = tmp_path / "numba", tmp_path / "cuda"
    sphstudy_cli("-m", "re=20,40", *small, f"output={ref_out}", cwd=tmp_path)
    log = sphstudy_cli("-m", "re=20,40", *small, "backend=cuda", f"output={gpu_out}", "hydra/launcher=dask",
                       "hydra.launcher.n_workers=2", "hydra.launcher.resources={GPU:1}",
                       "hydra.launcher.worker_resources={GPU:1}", cwd=tmp_path)
    assert [line.split()[2] for line in progress_lines(log)] == ["1/2", "2/2"]

    def cd_by_re(out):
        runs = [runfile.open_run(f) for f in sorted((out / "runs").glob("*/run.nc"))]
        return {yaml.safe_load(ds.attrs["config_yaml"])["re"]: (yaml.safe_load(ds.attrs["config_yaml"])["backend"],
                                                                ds["cd"].values) for ds in runs}

    ref, got = cd_by_re(ref_out), cd_by_re(gpu_out)
    assert sorted(ref) == sorted(got) == [20.0, 40.0]
    for re_ in ref:
        assert (ref[re_][0], got[re_][0]) == ("numba", "cuda")
        np.testing.assert_allclose(got[re_][1], ref[re_][1], rtol=1e-9)
