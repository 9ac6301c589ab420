"""Bad input fails before any compute: the message names parameter, value and rule; exit 2; nothing written.
Also: the config groups in conf/ agree with sphstudy.registry, and conf/config.yaml with the schema."""
import os
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import pytest

from sphstudy import cli
from sphstudy.config import RunConfig
from sphstudy.registry import REGISTRIES

ROOT = Path(__file__).resolve().parents[1]

BAD = [
    ("kernel=foo", "kernel"), ("viscosity=bar", "viscosity"), ("eos=ideal", "eos"),
    ("alpha=0", "alpha"), ("alpha=-1", "alpha"), ("resolution=3", "resolution"), ("re=0", "re"), ("re=-5", "re"),
    ("beta=-0.1", "beta"), ("lam=0.5", "lam"), ("side=1.5", "side"), ("shift=3.5", "shift"), ("t_end=0", "t_end"),
    ("re=abc", "re"), ("resolution=6.5", "resolution"), ("domain=circle", "domain"), ("backend=opencl", "backend"),
    ("nonsense=1", "nonsense"), ("numerics.euler_period=0", "numerics.euler_period"),
    ("numerics.c_cfl=0", "numerics.c_cfl"), ("numerics.c_visc=2", "numerics.c_visc"),
    ("numerics.beta_max=0.5", "numerics.beta_max"), ("numerics.sample_every=-1", "numerics.sample_every"),
    ("steady.tol=0", "steady.tol"), ("steady.periods=0", "steady.periods"), ("steady.window=abc", "steady.window"),
    ("steady.enabled=maybe", "steady.enabled"), ("limits.clump_fraction=1.5", "limits.clump_fraction"),
    ("limits.max_density_error=-1", "limits.max_density_error"), ("limits.dt_collapse=0", "limits.dt_collapse"),
    ("regularisation=tvd", "regularisation"), ("numerics.shift_correction=quadratic", "numerics.shift_correction"),
    ("numerics.shift_correction=taylor", "numerics.shift_correction"),
    ("scheme=modern numerics.shift_mean=half", "numerics.shift_mean"),
    ("scheme=modern numerics.shift_mean=removed numerics.shift_correction=taylor", "numerics.shift_mean"),
    ("regularisation=shift numerics.shifting=fickian", "numerics.shifting"),
    ("t_end=123456.5", "t_end"), ("t_end=20000", "t_end"), ("resolution=200000", "resolution"),
    ("scene=channel resolution=100000", "resolution"),
    ("numerics.perturb_amplitude=2", "numerics.perturb_amplitude"),
    ("numerics.perturb_time=0", "numerics.perturb_time"),
    ("scene=channel backend=cuda numerics.perturb_amplitude=0.1", "numerics.perturb_amplitude"),
    ("numerics.kernel_correction=some", "numerics.kernel_correction"),
    ("backend=cuda numerics.kernel_correction=all", "numerics.kernel_correction"),
    ("scheme=paper regularisation=tvf", "regularisation"), ("scheme=modern backend=cuda regularisation=tvf",
                                                            "regularisation"),
    ("scheme=modern regularisation=tvf numerics.tvf_pb=-1", "numerics.tvf_pb"),
    ("refinement.levels=5", "refinement.levels"),
    ("scheme=modern refinement.levels=2 scene=channel resolution=30", "resolution"),
    ("refinement.levels=2 backend=cuda", "backend"), ("refinement.levels=2 integrator=paper", "integrator"),
    ("scheme=modern refinement.levels=2 regularisation=tvf", "regularisation"),
    ("scheme=modern refinement.levels=2 numerics.body_density=fluid_average", "numerics.body_density"),
    ("scheme=modern refinement.levels=2 refinement.radius=0.6", "refinement.radius"),
    ("scheme=modern refinement.levels=2 refinement.reinit_every=-1", "refinement.reinit_every"),
    ("scheme=modern refinement.levels=2 resolution=16 refinement.wake_length=3.5", "refinement.wake_length"),
    ("scheme=modern refinement.levels=2 resolution=16 refinement.wake_width=9", "refinement.wake_width"),
    ("scheme=modern refinement.levels=2 side=9 resolution=17", "resolution"),
    ("scheme=modern refinement.levels=3 resolution=12 refinement.radius=1", "refinement.radius"),
]


@pytest.mark.parametrize("override,parameter", BAD)
def test_bad_input_names_parameter_and_writes_nothing(override, parameter, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([*override.split(), f"output={tmp_path / 'out'}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("sphstudy: error: ") and f"{parameter}=" in err and "not allowed" in err
    assert next(o for o in override.split() if o.startswith(parameter + "=")).split("=", 1)[1] in err  # the value
    assert len(err.strip().splitlines()) == 1  # one clear line, no traceback
    assert not (tmp_path / "out").exists()


def test_bad_value_inside_a_sweep_fails_before_any_job(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["-m", "re=20,-1", "resolution=6", "side=5", "t_end=0.1", f"output={tmp_path / 'out'}"])
    assert exc.value.code == 2
    assert "re=-1.0 is not allowed" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args", [["re=abc"], ["-m", "kernel=cubic,foo"]])
def test_cli_subprocess_exit_code_and_clean_stderr(args, tmp_path):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "sphstudy", *args, f"output={out}"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and "sphstudy: error:" in p.stderr
    assert ("re=" if args == ["re=abc"] else "kernel='foo'") in p.stderr
    assert not out.exists() and not (tmp_path / "outputs").exists() and not (tmp_path / "multirun").exists()


def test_config_groups_agree_with_registries():
    conf = cli.conf_dir()
    for slot, reg in REGISTRIES.items():
        files = sorted(p.stem for p in (conf / slot).glob("*.yaml"))
        assert files == sorted(reg.names), f"conf/{slot}/ is stale: run sphstudy.cli.write_conf_groups()"
        for name in reg.names:
            assert (conf / slot / f"{name}.yaml").read_text() == cli.group_file_text(slot, name)


def test_every_registry_name_composes_as_typed():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(cli.conf_dir()), version_base="1.3"):
        for slot, reg in REGISTRIES.items():
            for name in reg.names:
                cfg = compose(config_name="config", overrides=[f"{slot}={name}"])
                assert cfg[slot] == name


def test_default_config_is_the_schema_default():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(cli.conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config")
    physics, app = cli.split(cfg)
    assert physics == asdict(RunConfig()), "conf/config.yaml and sphstudy/config.py RunConfig disagree"
    assert app == {"output": "results", "progress": True}


def test_conf_is_found_as_package_data_too():
    """A wheel carries conf/ as sphstudy/conf (a symlink in the tree); both resolve to config.yaml."""
    import sphstudy

    pkg_conf = Path(sphstudy.__file__).resolve().parent / "conf"
    assert (pkg_conf / "config.yaml").is_file()
    assert os.path.samefile(pkg_conf / "config.yaml", ROOT / "conf" / "config.yaml")
    assert cli.conf_dir() == ROOT / "conf"


def test_unknown_nested_key_and_bad_snapshot_times_are_named():
    from sphstudy.config import ConfigError, validate

    with pytest.raises(ConfigError) as err:
        validate({"numerics": {"euler_periode": 10}})
    assert err.value.parameter == "numerics.euler_periode" and "euler_period" in err.value.allowed
    with pytest.raises(ConfigError) as err:
        validate({"numerics": {"snapshot_times": [5.0, -1.0]}})
    assert err.value.parameter == "numerics.snapshot_times"
