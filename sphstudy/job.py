"""One job: run a config or skip it (complete, or another live process holds it), under the run folder's
lock, resuming from a checkpoint, and write its run file and Cd figure.  Every launcher calls
:func:`execute` (through :func:`sphstudy.cli.task`)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from . import runfile, store
from .checkpoint import checkpoint_time
from .jobconfig import APP_KEYS, split
from .lock import RunLock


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
    from .cdplot import plot_cd
    from .config import SWEPT

    start, end, kind = runfile.steady_window(result, case.config)
    title = " ".join(f"{k}={case.config[k]}" for k in SWEPT) + f"\n{result.status}: {result.reason}"
    cd = float((result.steady or {}).get("cd", float("nan")))
    try:
        plot_cd(Path(folder) / store.FIGURE_FILE, result.series, title, (start, end), cd)
    except Exception as exc:  # noqa: BLE001
        print(f"sphstudy: warning: no figure for {folder}: {exc}")


def _check_backend(name: str) -> None:
    """A backend that cannot run on this machine (backend=cuda without a GPU) fails before anything is written."""
    from .config import ConfigError
    from .solver.backend import check_available

    try:
        check_available(name)
    except RuntimeError as exc:
        raise ConfigError("backend", name, str(exc)) from None


def execute(cfg, label: str | None = None) -> dict:
    """Run one job or skip it: the task function of every launcher.

    ``cfg`` is a composed config (DictConfig or dict: physics keys plus ``output``/``progress``).
    Returns a dict with the run folder, whether it was skipped, status and steady Cd (status
    'running' when another process holds the run's lock).
    """
    from .config import ConfigError, derive
    from .run import run_case
    from .warmstart import check_source

    physics, app = split(cfg)
    case = derive(physics)  # raises ConfigError before anything is written
    _check_backend(case.config["backend"])
    output = Path(app.get("output", "results"))
    check_source(case.config, output, ConfigError)  # numerics.start_from: before anything is written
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
            result = run_case(case, progress=progress, checkpoint=checkpoint, output=output)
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
