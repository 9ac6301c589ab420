"""``python -m sphstudy``: compose a run (or a sweep) with Hydra, check it, run it or skip it.

One job = one run folder ``<output>/runs/<hash>/`` named by the hash of the resolved physics
config (:func:`sphstudy.store.config_hash`).  A job whose complete run file of this code's
``store.PHYSICS_VERSION`` exists computes nothing and says so in one line; a stale one (another
version) is moved aside and computed again; a job with a checkpoint resumes from it.  A job takes
the folder's lock (:class:`sphstudy.lock.RunLock`, valid across hosts) before it writes anything
and skips the run while another live process holds it.  Every launcher (basic, joblib,
``hydra/launcher=dask``) calls the same task function, :func:`execute`.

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
from dataclasses import dataclass
from pathlib import Path

from hydra.core.config_store import ConfigStore

from . import runfile, store
from .checkpoint import checkpoint_time
from .config import RunConfig
from .lock import RunLock
from .registry import REGISTRIES

#: keys of the composed config that are not physics (never part of the run hash)
APP_KEYS = ("output", "progress")


def conf_dir() -> Path:
    """The directory holding ``config.yaml``: top-level ``conf/`` of a checkout, else package data."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "conf", here / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"no conf/config.yaml next to {here} (checked {here.parent / 'conf'} and {here / 'conf'})")


@dataclass
class StudyConfig(RunConfig):
    """The Hydra schema: the physics of one run (``RunConfig``) plus where and how to write it."""

    output: str = "results"  # run folders land in <output>/runs/<hash>/
    progress: bool = True  # tqdm bar per run (shown only when stderr is a terminal)


ConfigStore.instance().store(name="sphstudy_schema", node=StudyConfig)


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


# -- the task ---------------------------------------------------------------------------------------
def _label() -> str:
    """The overrides of this job as typed (``re=40 alpha=1.2``), or '' outside Hydra."""
    try:
        from hydra.core.hydra_config import HydraConfig

        over = [o for o in HydraConfig.get().overrides.task
                if not o.lstrip("+~").startswith(("hydra", *(f"{k}=" for k in APP_KEYS)))]
        return " ".join(over)
    except Exception:  # noqa: BLE001 - not inside a Hydra job
        return ""


def _fmt(x, spec=".4f") -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return "-"
    return "-" if x != x else format(x, spec)


def _progress_bar(case, label: str, enabled: bool):
    """A tqdm bar over t* for one run, or None; tqdm shows nothing when stderr is not a terminal."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=case.t_end, desc=label or "run", unit="t*", leave=False, disable=None, file=sys.stderr,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t*={n:.2f}/{total:g} [{elapsed}{postfix}]")


class LockLost(RuntimeError):
    """The run's lock was taken over (its heartbeat was judged stale): another process computes it."""


#: test hook: set to a file path, the first run (in any process) that writes a checkpoint creates that
#: file and kills its own process with SIGKILL, as a node failure would; later runs are left alone
KILL_AFTER_CHECKPOINT_ENV = "SPHSTUDY_TEST_KILL_AFTER_CHECKPOINT"


def _kill_after_checkpoint(checkpoint: Path):
    """A callable for each progress call: SIGKILLs this process once it has written ``checkpoint``,
    when KILL_AFTER_CHECKPOINT_ENV names a marker file not yet created (else it does nothing)."""
    marker = os.environ.get(KILL_AFTER_CHECKPOINT_ENV)
    if not marker:
        return lambda: None
    before = checkpoint.stat().st_mtime_ns if checkpoint.exists() else None

    def check():
        try:
            mtime = checkpoint.stat().st_mtime_ns
        except FileNotFoundError:
            return
        if mtime == before:
            return  # the checkpoint this run resumed from
        try:
            os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
        except FileExistsError:
            return
        import signal

        os.kill(os.getpid(), signal.SIGKILL)

    return check


def _skip_complete(tag: str, run_file: Path, folder: Path, digest: str) -> dict:
    info = runfile.read_summary(run_file)
    print(f"sphstudy: skip {tag}: complete result exists, {run_file} "
          f"[{info['status']}, Cd = {_fmt(info['steady_cd'])}]", flush=True)
    return dict(info, run_dir=str(folder), hash=digest, skipped=True)


def cd_figure(folder: Path, case, result) -> None:
    """The run's Cd(t*) figure, cd.png, beside its run file (a figure is not worth losing a run over)."""
    from .config import SWEPT
    from .report.figures import plot_cd

    start, end, kind = runfile.steady_window(result, case.config)
    title = " ".join(f"{k}={case.config[k]}" for k in SWEPT) + f"\n{result.status}: {result.reason}"
    cd = float((result.steady or {}).get("cd", float("nan")))
    try:
        plot_cd(Path(folder) / store.FIGURE_FILE, result.series, title, (start, end), cd)
    except Exception as exc:  # noqa: BLE001
        print(f"sphstudy: warning: no figure for {folder}: {exc}")


def execute(cfg, label: str | None = None) -> dict:
    """Run one job or skip it: the task function of every launcher.

    ``cfg`` is a composed config (DictConfig or dict: physics keys plus ``output``/``progress``).
    Returns a dict with the run folder, whether it was skipped, status and steady Cd (status
    'running' when another process holds the run's lock).
    """
    from .config import derive
    from .run import run_case

    physics, app = split(cfg)
    case = derive(physics)  # raises ConfigError before anything is written
    output = Path(app.get("output", "results"))
    digest = store.config_hash(case.config)
    folder = store.run_dir(output, digest)
    run_file = folder / store.RUN_FILE
    label = _label() if label is None else label
    tag = f"{digest}" + (f" ({label})" if label else "")
    if store.is_current(run_file):
        return _skip_complete(tag, run_file, folder, digest)
    lock = RunLock(folder / store.LOCK_FILE)
    if not lock.acquire():
        owner = lock.owner or {}
        print(f"sphstudy: skip {tag}: running in process {owner.get('pid', '?')} on {owner.get('host', '?')} "
              f"({lock.path})", flush=True)
        return dict(run_dir=str(folder), hash=digest, skipped=True, status="running")
    try:
        if lock.took_over is not None:
            print(f"sphstudy: take over {tag}: the lock of process {lock.took_over.get('pid', '?')} on "
                  f"{lock.took_over.get('host', '?')} was stale (dead, or no heartbeat for {lock.timeout:g} s)",
                  flush=True)
        if store.is_current(run_file):  # finished while this job waited for the lock
            return _skip_complete(tag, run_file, folder, digest)
        if store.is_complete(run_file):
            version = store.physics_version(run_file)
            moved = store.set_aside(folder, version)
            print(f"sphstudy: stale {tag}: {run_file} was computed with physics version {version}, this code has "
                  f"{store.PHYSICS_VERSION}; moved to {', '.join(p.name for p in moved)}, computing it again",
                  flush=True)
        elif run_file.exists():
            print(f"sphstudy: redo {tag}: {run_file} is incomplete or unreadable", flush=True)
            run_file.unlink()
        checkpoint = folder / store.CHECKPOINT_FILE
        if checkpoint.exists():
            version = store.read_config(folder)[1] if (folder / store.CONFIG_FILE).exists() else 0
            if version != store.PHYSICS_VERSION:
                moved = store.set_aside(folder, version, names=(store.CHECKPOINT_FILE,))
                print(f"sphstudy: stale {tag}: its checkpoint is of physics version {version}, this code has "
                      f"{store.PHYSICS_VERSION}; moved to {moved[0].name}, starting again", flush=True)
        store.write_config(folder, case.config)
        resumed_from = checkpoint_time(checkpoint)
        if resumed_from is not None:
            print(f"sphstudy: resume {tag} from its checkpoint at t* = {resumed_from:.3f}", flush=True)
        threads = os.environ.get("SPHSTUDY_NUMBA_THREADS")
        if threads:
            import numba

            numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
        bar = _progress_bar(case, digest if not label else label, bool(app.get("progress", True)))
        kill_after = _kill_after_checkpoint(checkpoint)

        def progress(t_star, cd, eta_s):
            if lock.lost.is_set():
                raise LockLost(f"the lock {lock.path} was taken over by another process")
            kill_after()
            if bar is not None:
                bar.update(min(t_star, case.t_end) - bar.n)
                bar.set_postfix_str(f"Cd={cd:.4f}, ETA {max(eta_s, 0.0):.0f} s", refresh=True)

        try:
            result = run_case(case, progress=progress, checkpoint=checkpoint)
        except LockLost as exc:
            print(f"sphstudy: stop {tag}: {exc}; that process computes it", flush=True)
            return dict(run_dir=str(folder), hash=digest, skipped=True, status="running")
        finally:
            if bar is not None:
                bar.close()
        runfile.write_run(folder, case, result, resumed_from=resumed_from)
        cd_figure(folder, case, result)
        checkpoint.unlink(missing_ok=True)
    finally:
        lock.release()
    st = result.steady
    if st:
        answer = (f"Cd = {_fmt(st.get('cd'))} +- {_fmt(st.get('cd_uncertainty'), '.2g')}, "
                  f"St = {_fmt(st.get('strouhal'), '.3f')}")
    elif result.status == "ok":
        start, end, kind = runfile.steady_window(result, case.config)
        sel = runfile.in_window(result.series["t"], start, end, kind)
        mean = _fmt(result.series["cd"][sel].mean())
        answer = f"not steady, mean Cd over t* in ({max(start, 0.0):.2f}, {end:.2f}] = {mean}"
    else:
        answer = f"at t* = {result.t_fail:.3f}"
    print(f"sphstudy: {result.status} {tag}: {answer}; stopped at t* = {result.t_stop:.3f} ({result.reason}; "
          f"rule: {result.stop_rule}), {result.wall_s:.1f} s -> {run_file}", flush=True)
    return dict(run_dir=str(folder), hash=digest, skipped=False, status=result.status, reason=result.reason,
                steady_cd=st.get("cd", float("nan")), t_stop=result.t_stop)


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
