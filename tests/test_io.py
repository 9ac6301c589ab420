"""Run files: units and attributes present, atomic and complete; a truncated one is detected and redone;
the run hash; study dataset and summary."""
import math

import netCDF4
import numpy as np
import pytest

import sphstudy
from sphstudy import cli, runfile, store
from sphstudy import study as study_file
from sphstudy.config import SWEPT, derive, validate
from sphstudy.observers import RING_SERIES
from sphstudy.run import SERIES, RunResult

TINY = dict(resolution=6, side=5.0, re=20.0, t_end=0.15, steady={"enabled": False})


def _job(tmp_path, **extra):
    return {**TINY, **extra, "output": str(tmp_path), "progress": False}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("io")
    info = cli.execute(_job(out), label="tiny")
    return out, info


def test_run_file_is_self_describing(tiny_run):
    out, info = tiny_run
    folder = out / "runs" / info["hash"]
    assert info["hash"] == store.config_hash(validate(TINY)) and len(info["hash"]) == 12
    names = {p.name for p in folder.iterdir()}
    assert {"cd.png", "config.yaml", "run.nc"} <= names <= {"cd.png", "config.yaml", "run.nc", "snapshots.nc"}
    if "snapshots.nc" in names:  # numerics.final_snapshot / snapshot_times
        snap = runfile.open_run(folder / "snapshots.nc")
        assert snap.attrs["complete"] == 1 and snap["rho"].dims == ("snapshot", "particle")
    ds = runfile.open_run(folder / "run.nc")
    assert ds.attrs["complete"] == 1 and ds.attrs["status"] == "ok", ds.attrs["reason"]
    series = SERIES | RING_SERIES  # a run with a body records the circle integral too
    assert set(ds.data_vars) == set(series) - {"t"} and "t" in ds.coords and ds["t"].dims == ("sample",)
    for name in series:
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"] == series[name]
    for key in SWEPT:
        assert key in ds.coords and ds[key].ndim == 0
    assert str(ds["kernel"].values) == "quintic" and int(ds["resolution"].values) == 6
    for key in ("config_yaml", "status", "reason", "t_fail", "stop_rule", "steady_cd", "steady_cd_uncertainty",
                "steady_strouhal", "steady_cl_amplitude", "wall_s", "particle_steps", "steps", "compile_s",
                "threads", "host", "version_sphstudy", "version_numba", "version_numpy", "version_xarray",
                "git_commit", "git_dirty", "derived_nu", "derived_mach", "derived_h", "derived_p0"):
        assert key in ds.attrs, key
    for value in ds.attrs.values():
        assert isinstance(value, str | int | float | np.integer | np.floating)
    assert ds.attrs["particle_steps"] > 0 and math.isclose(ds.attrs["derived_nu"], 1 / 20)
    import yaml

    assert yaml.safe_load(ds.attrs["config_yaml"]) == validate(TINY)


def test_complete_run_is_skipped(tiny_run, capsys):
    out, info = tiny_run
    run_file = out / "runs" / info["hash"] / "run.nc"
    mtime = run_file.stat().st_mtime_ns
    again = cli.execute(_job(out), label="tiny")
    assert again["skipped"] and run_file.stat().st_mtime_ns == mtime
    assert "skip" in capsys.readouterr().out


def test_truncated_or_incomplete_run_file_is_redone(tmp_path, capsys):
    info = cli.execute(_job(tmp_path), label="tiny")
    run_file = tmp_path / "runs" / info["hash"] / "run.nc"
    good = runfile.open_run(run_file)
    data = run_file.read_bytes()
    run_file.write_bytes(data[: len(data) // 2])  # truncated (a killed copy, a full disk)
    assert not store.is_complete(run_file)
    study, report = study_file.collect(tmp_path)
    assert study is None and report["corrupt"] == [run_file]
    again = cli.execute(_job(tmp_path), label="tiny")
    assert not again["skipped"] and store.is_complete(run_file)
    assert "redo" in capsys.readouterr().out
    np.testing.assert_array_equal(runfile.open_run(run_file)["cd"].values, good["cd"].values)
    with netCDF4.Dataset(run_file, "a") as nc:  # readable, but not marked complete
        nc.delncattr("complete")
    assert not store.is_complete(run_file)
    assert not cli.execute(_job(tmp_path), label="tiny")["skipped"]
    assert store.is_complete(run_file)


def test_hash_ignores_non_physics_and_number_spelling():
    a = validate(dict(TINY))
    b = validate(dict(TINY, alpha=1.1, numerics={"checkpoint_every_s": 1.0}))
    c = validate(dict(TINY, resolution=6.0))
    assert store.config_hash(a) == store.config_hash(b) == store.config_hash(c)
    assert store.config_hash(a) != store.config_hash(validate(dict(TINY, re=21.0)))
    assert store.config_hash(a) != store.config_hash(validate(dict(TINY, numerics={"euler_period": 30})))


def _fake_result(cd_p, cd_v, t, status="ok", steady=None):
    n = len(t)
    series = {k: np.zeros(n) for k in SERIES}
    series.update(t=t, cd_pressure=cd_p, cd_viscous=cd_v, cd=cd_p + cd_v, cl=0.1 * np.sin(t))
    return RunResult(series=series, status=status, reason="steady" if steady else "t_end", t_stop=float(t[-1]),
                     t_fail=math.nan if status == "ok" else float(t[-1]), stop_rule="fake", wall_s=1.0,
                     compile_s=0.1, particle_steps=1000, steps=10, n_particles=100, threads=1, steady=steady or {})


def test_collect_and_summary_use_the_steady_window(tmp_path, capsys):
    t = np.arange(0, 12.0001, 0.05)
    cd_p, cd_v = 1.0 + np.exp(-t), 0.5 + 0.2 * np.exp(-t)
    sel = (t > 8.0) & (t <= 12.0)
    steady = {"rule": "mean: fake", "cd": float((cd_p + cd_v)[sel].mean()), "cd_uncertainty": 0.01,
              "strouhal": math.nan, "cl_amplitude": 0.05, "window": (8.0, 12.0)}
    for kernel, re, status in (("quintic", 60.0, "ok"), ("cubic", 60.0, "ok"), ("quintic", 20.0, "unstable")):
        case = derive(dict(TINY, kernel=kernel, re=re))
        runfile.write_run(tmp_path / "runs" / store.config_hash(case.config), case,
                     _fake_result(cd_p, cd_v, t, status, steady if status == "ok" else None))
    (tmp_path / "runs" / "0123456789ab").mkdir()
    store.write_config(tmp_path / "runs" / "0123456789ab", validate(TINY))  # started, never finished
    from sphstudy import collect

    assert collect.main([str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "incomplete" in printed and "0123456789ab" in printed and "unstable" in printed
    ds = sphstudy.open_study(tmp_path / "study.nc")
    assert ds.sizes["run"] == 3 and ds["cd"].dims == ("run", "sample")
    df = sphstudy.summary(ds)
    row = df.query("kernel == 'quintic' and re == 60").iloc[0]
    assert row["cd"] == pytest.approx(steady["cd"], rel=1e-12)
    assert row["cd_pressure"] == pytest.approx(cd_p[sel].mean(), rel=1e-12)  # over the steady window
    assert row["cd_viscous"] == pytest.approx(cd_v[sel].mean(), rel=1e-12)
    assert row["cd_uncertainty"] == 0.01 and math.isnan(row["strouhal"]) and row["status"] == "ok"
    bad = df.query("status == 'unstable'").iloc[0]
    assert math.isnan(bad["cd"]) and bad["re"] == 20
    before = (t > 12.0 - 1.0 - study_file.BEFORE_FAIL_WINDOW) & (t <= 12.0 - 1.0)  # the fake failed at t* 12
    assert bad["cd_before_fail"] == pytest.approx((cd_p + cd_v)[before].mean(), rel=1e-12)
    assert bad["cd_viscous_before_fail"] == pytest.approx(cd_v[before].mean(), rel=1e-12)
    assert math.isnan(row["cd_before_fail"])
    assert set(df.columns) >= set(SWEPT) | {"cd", "cd_uncertainty", "cd_pressure", "cd_viscous", "cl_amplitude",
                                            "strouhal", "status", "reason", "t_stop", "wall_s", "particle_steps"}


def test_no_cd_before_a_failure_inside_the_start_up(tmp_path):
    """A run that fails at t* 3 has no 4 t* of flow before it: its before-failure Cd is NaN, not the
    impulsive start's transient; one failing at t* 8 gets the mean over t* 3-7."""
    for t_fail in (3.0, 8.0):
        t = np.arange(0, t_fail + 1e-9, 0.05)
        case = derive(dict(TINY, re=20.0 + t_fail))
        runfile.write_run(tmp_path / "runs" / store.config_hash(case.config), case,
                     _fake_result(2.0 + np.exp(-t), 0.5 + 0 * t, t, "unstable"))
    df = sphstudy.summary(study_file.collect(tmp_path / "runs")[0]).set_index("re")
    assert math.isnan(df.loc[23.0, "cd_before_fail"])
    t = np.arange(0, 8.0 + 1e-9, 0.05)
    before = (t > 3.0) & (t <= 7.0)
    assert df.loc[28.0, "cd_before_fail"] == pytest.approx((2.5 + np.exp(-t))[before].mean(), rel=1e-12)


def test_an_option_at_its_implicit_default_keeps_the_hash_of_configs_without_it(monkeypatch):
    """An option listed in IMPLICIT_DEFAULTS, at its listed value, hashes as a config without the key."""
    cfg = validate(TINY)
    without = {k: (dict(v) if isinstance(v, dict) else v) for k, v in cfg.items()}
    del without["numerics"]["euler_period"]
    before = store.config_hash(without)
    assert store.config_hash(cfg) != before  # not listed: the key is hashed
    monkeypatch.setattr(store, "IMPLICIT_DEFAULTS", {**store.IMPLICIT_DEFAULTS,
                                                  ("numerics", "euler_period"): cfg["numerics"]["euler_period"]})
    assert store.config_hash(cfg) == before
    assert store.config_hash(validate(dict(TINY, numerics={"euler_period": 30}))) != before


def test_runs_from_before_the_boundary_options_keep_their_hash():
    """body_density / outflow_density / buffer_mass at their implicit values hash as configs without them."""
    cfg = validate(TINY)
    older = {k: (dict(v) if isinstance(v, dict) else v) for k, v in cfg.items()}
    for key in ("body_density", "outflow_density", "buffer_mass"):
        del older["numerics"][key]
    assert store.config_hash(cfg) == store.config_hash(older)
    fixed = validate(dict(TINY, numerics={"body_density": "fluid_average", "outflow_density": "rho0"}))
    assert store.config_hash(fixed) != store.config_hash(cfg)
    modern = dict(TINY, open_boundary="characteristic")
    assert store.config_hash(validate(dict(modern, numerics={"buffer_mass": "volume"}))) != store.config_hash(
        validate(modern))


def test_run_file_and_config_record_the_physics_version(tiny_run):
    out, info = tiny_run
    folder = out / "runs" / info["hash"]
    assert store.physics_version(folder / "run.nc") == store.PHYSICS_VERSION >= 1
    assert runfile.read_summary(folder / "run.nc")["physics_version"] == store.PHYSICS_VERSION
    config, version = store.read_config(folder)
    assert version == store.PHYSICS_VERSION and config == validate(TINY)
    assert store.is_current(folder / "run.nc")


def _stale_copy(tiny_run, tmp_path, version: int | None):
    """A copy of the tiny run's folder whose run.nc says physics ``version`` (None: no attribute)."""
    import shutil

    out, info = tiny_run
    folder = tmp_path / "runs" / info["hash"]
    shutil.copytree(out / "runs" / info["hash"], folder)
    with netCDF4.Dataset(folder / "run.nc", "a") as nc:
        if version is None:
            nc.delncattr("physics_version")
        else:
            nc.physics_version = version
    return folder


@pytest.mark.parametrize("version", [None, store.PHYSICS_VERSION + 1])
def test_stale_run_is_moved_aside_and_computed_again_in_its_folder(tiny_run, tmp_path, capsys, version):
    """A complete run of another physics version (a file without the attribute is version 0) is not
    reused: it is moved to run.stale-v<N>.nc, with its figure, and run.nc is computed again."""
    folder = _stale_copy(tiny_run, tmp_path, version)
    old = version or 0
    assert store.is_complete(folder / "run.nc") and not store.is_current(folder / "run.nc")
    assert store.physics_version(folder / "run.nc") == old
    old_cd = runfile.open_run(folder / "run.nc")["cd"].values
    again = cli.execute(_job(tmp_path), label="tiny")
    assert not again["skipped"] and again["hash"] == folder.name
    assert f"stale {folder.name}" in capsys.readouterr().out
    aside = folder / f"run.stale-v{old}.nc"
    assert store.physics_version(aside) == old and (folder / f"cd.stale-v{old}.png").is_file()
    np.testing.assert_array_equal(runfile.open_run(aside)["cd"].values, old_cd)
    assert store.is_current(folder / "run.nc")
    assert cli.execute(_job(tmp_path), label="tiny")["skipped"]


def test_a_second_stale_copy_does_not_overwrite_the_first(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir()
    for text in ("one", "two"):
        (folder / "run.nc").write_text(text)
        store.set_aside(folder, 0)
    assert (folder / "run.stale-v0.nc").read_text() == "one" and (folder / "run.stale-v0.2.nc").read_text() == "two"


def test_checkpoint_of_another_physics_version_is_not_resumed(tmp_path, capsys):
    case = derive(TINY)
    folder = tmp_path / "runs" / store.config_hash(case.config)
    folder.mkdir(parents=True)
    store.write_text_atomic(folder / "config.yaml", store.config_yaml(case.config))  # no physics_version: 0
    (folder / "checkpoint.npz").write_bytes(b"state of older code")
    info = cli.execute(_job(tmp_path), label="tiny")
    printed = capsys.readouterr().out
    assert not info["skipped"] and "resume" not in printed and "checkpoint is of physics version 0" in printed
    assert (folder / "checkpoint.stale-v0.npz").read_bytes() == b"state of older code"
    assert store.is_current(folder / "run.nc") and np.isnan(runfile.read_summary(folder / "run.nc")["resumed_from_t"])


def test_collect_flags_stale_runs(tiny_run, tmp_path, capsys):
    from sphstudy import collect

    folder = _stale_copy(tiny_run, tmp_path, None)
    assert collect.main([str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert f"stale: {folder / 'run.nc'}" in printed and "1 stale" in printed
    ds = sphstudy.open_study(tmp_path / "study.nc")
    assert ds["stale"].values.tolist() == [1] and ds["physics_version"].values.tolist() == [0]
    row = sphstudy.summary(ds).iloc[0]
    assert bool(row["stale"]) and row["physics_version"] == 0
    assert collect.main([str(tmp_path), "--stale"]) == 0
    assert capsys.readouterr().out.split() == [str(folder / "run.nc")]
    out, _ = tiny_run
    assert collect.main([str(out), "--stale"]) == 0 and capsys.readouterr().out == ""
    df = sphstudy.summary(study_file.collect(out)[0])
    assert df["stale"].tolist() == [False] and df["physics_version"].tolist() == [store.PHYSICS_VERSION]
