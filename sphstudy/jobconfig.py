"""The composed config of one job: the schema Hydra checks it against (a run's physics plus where and how
to write it), registered as ``sphstudy_schema``, and its split into the physics and the output options."""
from __future__ import annotations

from dataclasses import dataclass

from hydra.core.config_store import ConfigStore

from .schema import RunConfig

#: keys of the composed config that are not physics (never part of the run hash)
APP_KEYS = ("output", "progress")


@dataclass
class StudyConfig(RunConfig):
    """The Hydra schema: the physics of one run (``RunConfig``) plus where and how to write it."""

    output: str = "results"  # run folders land in <output>/runs/<hash>/
    progress: bool = True  # tqdm bar per run (shown only when stderr is a terminal)


ConfigStore.instance().store(name="sphstudy_schema", node=StudyConfig)


# -- splitting a composed config ------------------------------------------------------------------
def _plain(cfg) -> dict:
    from omegaconf import DictConfig, OmegaConf

    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    return dict(cfg)


def split(cfg) -> tuple[dict, dict]:
    """(physics, app): the RunConfig part of a composed config and the output options."""
    plain = _plain(cfg)
    plain.pop("hydra", None)
    app = {k: plain.pop(k) for k in APP_KEYS if k in plain}
    return plain, app
