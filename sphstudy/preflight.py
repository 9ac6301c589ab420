"""Bad input never reaches a launcher: a Hydra callback that validates every job of a command line
(a ``-m`` sweep expanded) before Hydra creates a directory or starts a job.

:class:`Preflight` is registered in ``conf/config.yaml`` under ``hydra.callbacks``.  On the first bad
job it prints ``sphstudy: error: <parameter>=<value> is not allowed: <rule>`` to stderr and exits 2.
A value a config group does not have (``kernel=foo``) fails while Hydra composes the primary config,
before any callback; :func:`sphstudy.cli.main` turns that error into the same one line
(:func:`composition_error`).
"""
from __future__ import annotations

import itertools
import sys

from hydra.experimental.callback import Callback

from .registry import REGISTRIES


def _schema_keys(section: str) -> list[str]:
    """The keys the schema allows at ``section`` ('' for the top level, 'numerics', ...)."""
    from dataclasses import fields, is_dataclass

    from .jobconfig import StudyConfig

    node = StudyConfig
    for part in filter(None, section.split(".")):
        sub = {f.name: f for f in fields(node)}.get(part)
        factory = getattr(sub, "default_factory", None) if sub is not None else None
        node = factory() if callable(factory) else None
        if not is_dataclass(node):
            return []
    return [f.name for f in fields(node)]


def composition_error(exc: Exception, combo: list[str]):
    """Turn a Hydra/OmegaConf composition error into a ConfigError naming parameter, value and rule;
    ``combo`` (the job's overrides as typed) supplies the value where the error does not carry it."""
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

    from .config import ConfigError

    values = {}
    for o in combo:
        key, _, value = o.lstrip("+~").partition("=")
        values[key] = value
    chain, e = [], exc
    while e is not None and len(chain) < 10:
        chain.append(e)
        e = e.__cause__ or e.__context__
    for e in chain:
        if isinstance(e, MissingConfigException) and e.missing_cfg_file and "/" in str(e.missing_cfg_file):
            slot, _, name = str(e.missing_cfg_file).rpartition("/")
            if slot in REGISTRIES:
                return ConfigError(slot, name, f"one of {', '.join(REGISTRIES[slot].names)}")
            return ConfigError(slot, name, f"one of {', '.join(e.options or [])}")
        key = getattr(e, "full_key", None)
        if isinstance(e, ValidationError) and key:
            msg = str(e).splitlines()[0]
            kind = msg.rsplit("converted to ", 1)[-1].lower() if "converted to " in msg else None
            return ConfigError(str(key), values.get(str(key), getattr(e, "value", None)),
                               f"must be of type {kind}" if kind else f"wrong type ({msg})")
        if isinstance(e, ConfigKeyError | ConfigAttributeError) and key:
            section, _, _ = str(key).rpartition(".")
            known = _schema_keys(section)
            return ConfigError(str(key), values.get(str(key)), f"unknown parameter; allowed: {', '.join(known)}")
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return ConfigError(" ".join(combo) or "config", "?", first)


def sweep_jobs(overrides: list[str]) -> list[list[str]]:
    """The override list of every job of a sweep: the cartesian product of the sweep overrides' values
    (``re=20,40``, ``range(...)``, ``choice(...)``), in Hydra's order, each job with the plain overrides."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    axes = []
    for o in OverridesParser.create().parse_overrides(overrides):
        key = o.get_key_element()
        if o.is_sweep_override():
            axes.append([f"{key}={v}" for v in o.sweep_string_iterator()])
        else:
            axes.append([o.input_line])
    return [list(combo) for combo in itertools.product(*axes)]


def fail(exc) -> None:
    """Print the one-line error of a bad job and exit 2 (nothing is written)."""
    print(f"sphstudy: error: {exc}", file=sys.stderr, flush=True)
    raise SystemExit(2)


class Preflight(Callback):
    """Validates the job (run) or every job (multirun) against the schema and the rules of
    :func:`sphstudy.config.validate`, before Hydra writes anything."""

    def on_run_start(self, config, **kwargs) -> None:
        from .config import ConfigError, validate
        from .jobconfig import split

        try:
            validate(split(config)[0])
        except ConfigError as exc:
            fail(exc)

    def on_multirun_start(self, config, **kwargs) -> None:
        from hydra import compose
        from hydra.errors import HydraException
        from omegaconf import OmegaConf
        from omegaconf.errors import OmegaConfBaseException

        from .config import ConfigError, validate
        from .jobconfig import split

        task = [o for o in OmegaConf.to_container(config.hydra.overrides.task, resolve=False)
                if not o.lstrip("+~").startswith("hydra")]
        config_name = kwargs.get("config_name") or "config"
        for combo in sweep_jobs(task):
            try:
                cfg = compose(config_name=config_name, overrides=combo)
                validate(split(cfg)[0])
            except (HydraException, OmegaConfBaseException) as exc:
                fail(composition_error(exc, combo))
            except ConfigError as exc:
                fail(exc)
