"""``python -m sphstudy``: compose a run (or a sweep) with Hydra, check it, run it or skip it.

One job = one run folder ``<output>/runs/<hash>/`` named by the hash of the resolved physics
config (:func:`sphstudy.store.config_hash`).  A job whose complete run file of this code's
``store.PHYSICS_VERSION`` exists computes nothing and says so in one line; a stale one (another
version) is moved aside and computed again; a job with a checkpoint resumes from it.  A job takes
the folder's lock (:class:`sphstudy.lock.RunLock`, valid across hosts) before it writes anything
and skips the run while another live process holds it.  Every launcher (basic, joblib,
``hydra/launcher=dask``) calls the same task function, :func:`task` (:func:`sphstudy.job.execute`).

Bad input never reaches a launcher: the Hydra callback :class:`sphstudy.preflight.Preflight`
validates every job of the command line first (``-m`` sweeps expanded), prints ``sphstudy: error:
<parameter>=<value> is not allowed: <rule>`` to stderr and exits 2, before Hydra creates a directory.

Where the configs are: the top-level ``conf/`` of a source checkout (editable install) is the
source of truth; a built wheel carries the same files as package data ``sphstudy/conf/``
(``sphstudy/conf`` is a symlink to ``../conf`` in the tree, followed when the wheel is built).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from .job import KILL_AFTER_CHECKPOINT_ENV, execute
from .jobconfig import APP_KEYS, StudyConfig, split
from .registry import REGISTRIES

__all__ = ["APP_KEYS", "KILL_AFTER_CHECKPOINT_ENV", "StudyConfig", "conf_dir", "execute", "main", "split", "task",
           "write_conf_groups"]


def conf_dir() -> Path:
    """The directory holding ``config.yaml``: top-level ``conf/`` of a checkout, else package data."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "conf", here / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"no conf/config.yaml next to {here} (checked {here.parent / 'conf'} and {here / 'conf'})")


# -- config groups generated from the registries ------------------------------------------------
def group_file_text(slot: str, name: str) -> str:
    """The text of ``conf/<slot>/<name>.yaml``: sets the top-level key ``slot`` to ``name``."""
    note = REGISTRIES[slot].notes.get(name, "")
    return (f"# @package _global_\n"
            f"# generated from sphstudy.registry.REGISTRIES[{slot!r}] by sphstudy.cli.write_conf_groups(); "
            f"do not edit\n"
            f"# {note}\n"
            f"{slot}: {name}\n")


def write_conf_groups(root: Path | None = None) -> list[Path]:
    """(Re)write one config group per registry slot, one file per registered name; drop stale files."""
    root = Path(root) if root is not None else conf_dir()
    written = []
    for slot, reg in REGISTRIES.items():
        group = root / slot
        group.mkdir(parents=True, exist_ok=True)
        for stale in group.glob("*.yaml"):
            if stale.stem not in reg.names:
                stale.unlink()
        for name in reg.names:
            path = group / f"{name}.yaml"
            text = group_file_text(slot, name)
            if not path.exists() or path.read_text() != text:
                path.write_text(text)
            written.append(path)
    return written


# -- entry point -----------------------------------------------------------------------------------
def task(cfg) -> dict:
    """The function every launcher calls per job (module level, so it pickles by reference)."""
    return execute(cfg)


def _hydra_task():
    import hydra

    return hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(task)


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``sphstudy ...`` and ``python -m sphstudy ...``).  Every job is validated before
    anything is written (:class:`sphstudy.preflight.Preflight`); an error of composition (a value a config
    group lacks, a wrong type, an unknown key) is reported in the same one line, exit status 2."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from .preflight import composition_error, fail

    args = list(sys.argv[1:] if argv is None else argv)
    sys.argv = [sys.argv[0], *args]
    before = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"  # composition errors reach this function instead of Hydra's printer
    try:
        _hydra_task()()
    except (HydraException, OmegaConfBaseException) as exc:
        fail(composition_error(exc, [a for a in args if "=" in a and not a.startswith("-")]))
    finally:
        if before is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = before


if __name__ == "__main__":
    main()
