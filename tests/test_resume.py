"""A run killed with SIGKILL resumes from its checkpoint and ends with the same series as an
uninterrupted run (bitwise: the run loop is deterministic); a dask worker killed mid-sweep does not
lose the sweep."""
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sphstudy import checkpoint, runfile, store
from sphstudy.cli import KILL_AFTER_CHECKPOINT_ENV

# a checkpoint at every sample (checkpoint_every_s=1e-6), stable to its end
CASE = ["resolution=8", "side=6", "t_end=1.2", "steady.enabled=false", "numerics.checkpoint_every_s=1e-6"]


def start(args, cwd, env=None):
    return subprocess.Popen([sys.executable, "-m", "sphstudy", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=None if env is None else {**os.environ, **env})


def kill_after_checkpoint(marker: Path) -> dict:
    """The environment that makes the first run to write a checkpoint SIGKILL its own process."""
    return {KILL_AFTER_CHECKPOINT_ENV: str(marker)}


def series(run_file: Path) -> dict:
    ds = runfile.open_run(run_file)
    return {k: ds[k].values for k in ("t", "cd", "cd_pressure", "cd_viscous", "cl", "max_density_error")}


def test_sigkill_then_rerun_resumes_to_the_same_result(tmp_path):
    out = tmp_path / "killed"
    marker = tmp_path / "killed.marker"
    proc = start([*CASE, f"output={out}"], tmp_path, env=kill_after_checkpoint(marker))
    log, _ = proc.communicate(timeout=300)
    assert proc.returncode == -signal.SIGKILL, log  # killed right after its first checkpoint
    assert marker.exists()
    folders = list(out.glob("runs/*"))
    assert len(folders) == 1, log
    folder = folders[0]
    assert not (folder / "run.nc").exists()
    assert (folder / "checkpoint.npz").exists() and (folder / "running.json").exists()
    t_ckpt = checkpoint.checkpoint_time(folder / "checkpoint.npz")
    rerun = subprocess.run([sys.executable, "-m", "sphstudy", *CASE, f"output={out}"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "resume" in rerun.stdout and store.is_complete(folder / "run.nc")
    assert not (folder / "checkpoint.npz").exists()
    resumed = runfile.open_run(folder / "run.nc")
    assert resumed.attrs["resumed_from_t"] == pytest.approx(t_ckpt) and t_ckpt > 0
    ref_out = tmp_path / "straight"
    subprocess.run([sys.executable, "-m", "sphstudy", *CASE, f"output={ref_out}"], cwd=tmp_path, check=True,
                   capture_output=True, timeout=300)
    ref_file = ref_out / "runs" / folder.name / "run.nc"  # same physics, same hash
    ref, got = series(ref_file), series(folder / "run.nc")
    for key in ref:
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)
    ref_attrs = runfile.read_summary(ref_file)
    assert resumed.attrs["steps"] == ref_attrs["steps"] and resumed.attrs["status"] == ref_attrs["status"]


def test_killed_dask_worker_does_not_lose_the_sweep(tmp_path):
    """One worker SIGKILLs itself right after its first checkpoint; its job moves to a live worker,
    which takes over the dead worker's lock and resumes from the checkpoint."""
    out = tmp_path / "results"
    marker = tmp_path / "killed.marker"
    proc = start(["-m", "re=20,40", *CASE, f"output={out}", "hydra/launcher=dask", "hydra.launcher.n_workers=2",
                  "hydra.launcher.threads_per_worker=1"], tmp_path, env=kill_after_checkpoint(marker))
    log, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, log
    assert marker.exists(), log  # a worker was killed
    files = sorted(out.glob("runs/*/run.nc"))
    assert len(files) == 2 and all(store.is_current(f) for f in files), log
    assert "sphstudy: take over" in log and "sphstudy: resume" in log, log
    resumed = [f for f in files if math.isfinite(runfile.read_summary(f)["resumed_from_t"])]
    assert len(resumed) == 1 and runfile.read_summary(resumed[0])["resumed_from_t"] > 0
    assert not list(out.glob("runs/*/running.json")) and not list(out.glob("runs/*/checkpoint.npz"))


def test_checkpoint_keeps_snapshots_and_wall_time(tmp_path):
    """Snapshots taken before a checkpoint survive the resume (none is taken twice), and the run's
    wall time counts every segment."""
    from sphstudy.config import derive
    from sphstudy.run import cylinder_run, run_case

    cfg = dict(resolution=8, side=6.0, t_end=0.4, steady={"enabled": False},
               numerics={"snapshot_times": [0.1, 0.3], "final_snapshot": False})
    case = derive(cfg)
    first = cylinder_run(case)
    while first.backend.solver.time < 0.2:
        first.advance()
    first.sample()
    first.snapshots.append(first.snapshot())  # stands for the t* 0.1 snapshot, taken before the checkpoint
    time.sleep(0.3)
    ckpt = tmp_path / "checkpoint.npz"
    spent = first.wall_seconds()  # before saving: the checkpoint stores at least this much
    first.save_checkpoint(ckpt)

    resumed = cylinder_run(case)
    resumed.load_checkpoint(ckpt)
    assert len(resumed.snapshots) == 1
    np.testing.assert_array_equal(resumed.snapshots[0]["pos"], first.snapshots[0]["pos"])
    assert resumed.wall_seconds() >= spent

    result = run_case(case, checkpoint=ckpt)
    assert [round(s["t"], 1) for s in result.snapshots] == [0.2, 0.3]  # the old one kept, t* 0.1 not retaken
    assert result.wall_s >= spent
