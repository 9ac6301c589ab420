"""The run lock: at most one process computes a run folder, across the hosts of a shared file system.

A lock is the file ``running.json`` in the run folder, holding the owner's host, pid, start time and
a random token.  It is created atomically: the content goes to a private file that is hard-linked to
the lock's name (``os.link`` fails when the name exists, on NFS too), or, where the file system has no
hard links, by ``os.open(O_CREAT | O_EXCL)``.  While the run goes on a daemon thread touches the lock
every ``heartbeat`` seconds; its mtime is the heartbeat.

A lock is stale, and is taken over, when its heartbeat is older than ``timeout`` seconds (measured
against the mtime of a file just created in the same folder, so both times come from the file
server's clock), or at once when its owner is a dead process of this host.  Taking over is atomic
too: the stale lock is renamed to a unique name (one renamer wins), checked to be the very file
that was judged stale (same inode and mtime; otherwise it is put back), and the lock is created
again as above.  A holder whose lock was taken over (its heartbeat thread finds another token)
sees ``RunLock.lost`` set and must stop.

``timeout`` and ``heartbeat`` default to LOCK_TIMEOUT_S and HEARTBEAT_S, or to the environment
variables SPHSTUDY_LOCK_TIMEOUT_S and SPHSTUDY_LOCK_HEARTBEAT_S where set.
"""
from __future__ import annotations

import json
import os
import socket
import threading
import time
import uuid
from pathlib import Path

#: seconds without a heartbeat after which a lock of another host (or of a live but stuck process)
#: is taken over
LOCK_TIMEOUT_S = 120.0
#: seconds between two heartbeats of the holder
HEARTBEAT_S = 10.0
TIMEOUT_ENV = "SPHSTUDY_LOCK_TIMEOUT_S"
HEARTBEAT_ENV = "SPHSTUDY_LOCK_HEARTBEAT_S"

#: tokens of the locks this process holds now (a lock of this pid with another token is left over)
_HELD: set[str] = set()


def _seconds(env: str, default: float) -> float:
    text = os.environ.get(env)
    if text is None or text.strip() == "":
        return default
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{env}={text!r} is not allowed: must be a number of seconds > 0") from None
    if not value > 0 or value != value or value == float("inf"):
        raise ValueError(f"{env}={text!r} is not allowed: must be a number of seconds > 0")
    return value


def settings() -> tuple[float, float]:
    """(timeout, heartbeat) in seconds, from the environment or the module defaults; the heartbeat
    must be at most a third of the timeout."""
    timeout = _seconds(TIMEOUT_ENV, LOCK_TIMEOUT_S)
    heartbeat = _seconds(HEARTBEAT_ENV, min(HEARTBEAT_S, timeout / 3))
    if heartbeat > timeout / 3:
        raise ValueError(f"{HEARTBEAT_ENV}={heartbeat!r} is not allowed: must be at most a third of the lock "
                         f"timeout {TIMEOUT_ENV}={timeout!r}")
    return timeout, heartbeat


def pid_alive(pid: int, started: float | None = None) -> bool:
    """Whether process ``pid`` of this host is alive (not a zombie) and is the one that wrote the lock."""
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil comes with dask.distributed
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    try:
        proc = psutil.Process(pid)
        if proc.status() == psutil.STATUS_ZOMBIE:
            return False
        return started is None or proc.create_time() <= float(started) + 1.0  # not a recycled pid
    except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
        return False


def read_owner(path: Path) -> dict | None:
    """The content of a lock file, or None when it is absent, empty or unreadable."""
    try:
        owner = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return owner if isinstance(owner, dict) else None


def _fs_now(folder: Path) -> float:
    """The file system's clock: the mtime of a file created in ``folder`` now (local clock on failure)."""
    probe = Path(folder) / f".clock.{socket.gethostname()}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        try:
            return os.fstat(fd).st_mtime
        finally:
            os.close(fd)
            probe.unlink(missing_ok=True)
    except OSError:
        return time.time()


class RunLock:
    """The lock of one run folder (see the module docstring): ``acquire()``, then ``release()``."""

    def __init__(self, path: Path, timeout: float | None = None, heartbeat: float | None = None):
        env_timeout, env_heartbeat = settings()
        self.path = Path(path)
        self.timeout = float(env_timeout if timeout is None else timeout)
        self.heartbeat = float(env_heartbeat if heartbeat is None else heartbeat)
        if not 0 < self.heartbeat <= self.timeout / 3:
            raise ValueError(f"heartbeat={self.heartbeat!r} is not allowed: must be > 0 and at most a third of "
                             f"timeout={self.timeout!r}")
        self.host = socket.gethostname()
        self.token = uuid.uuid4().hex
        self.owner: dict | None = None  # who holds it, after a failed acquire()
        self.took_over: dict | None = None  # whose stale lock was taken over, after acquire()
        self.lost = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- creating and judging ---------------------------------------------------------------------
    def _content(self) -> str:
        return json.dumps({"host": self.host, "pid": os.getpid(), "started": time.time(), "token": self.token,
                           "timeout_s": self.timeout, "heartbeat_s": self.heartbeat})

    def _create(self) -> bool:
        """Create the lock file atomically with our content; False when it exists."""
        tmp = self.path.with_name(f".{self.path.name}.{self.token}.tmp")
        tmp.write_text(self._content())
        try:
            os.link(tmp, self.path)
            return True
        except FileExistsError:
            return False
        except OSError:  # no hard links here: exclusive create, then write
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                return False
            with os.fdopen(fd, "w") as f:
                f.write(tmp.read_text())
            return True
        finally:
            tmp.unlink(missing_ok=True)

    def is_stale(self, owner: dict | None, stat: os.stat_result) -> bool:
        """Whether the lock with content ``owner`` and ``stat`` may be taken over."""
        if owner is not None and owner.get("host") == self.host:
            pid = int(owner.get("pid", -1))
            if pid == os.getpid():
                return owner.get("token") not in _HELD  # left by an earlier job of this process
            if pid > 0 and not pid_alive(pid, owner.get("started")):
                return True
        return _fs_now(self.path.parent) - stat.st_mtime > self.timeout

    def _take_over(self, stat: os.stat_result) -> None:
        """Move the stale lock (the file of ``stat``) aside; put it back if another file was moved."""
        aside = self.path.with_name(f".{self.path.name}.stale.{self.token}")
        try:
            os.rename(self.path, aside)
        except FileNotFoundError:
            return  # another process took it over first
        try:
            moved = os.stat(aside)
            if (moved.st_ino, moved.st_mtime_ns) != (stat.st_ino, stat.st_mtime_ns):
                try:  # a live lock (a new holder's, or one that beat meanwhile): restore it
                    os.link(aside, self.path)
                except OSError:
                    pass
        finally:
            aside.unlink(missing_ok=True)

    def acquire(self) -> bool:
        """Take the lock: True when this process now holds it (the heartbeat runs), False when another
        live holder has it (``self.owner`` says who)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(10):
            if self._create():
                _HELD.add(self.token)
                self._thread = threading.Thread(target=self._beat, name=f"lock {self.path}", daemon=True)
                self._thread.start()
                return True
            try:
                stat = os.stat(self.path)
            except FileNotFoundError:
                continue  # released in between
            owner = read_owner(self.path)
            if not self.is_stale(owner, stat):
                self.owner = owner or {}
                return False
            self.took_over = owner or {}
            self._take_over(stat)
        self.owner = read_owner(self.path) or {}
        return False

    # -- holding ------------------------------------------------------------------------------------
    def holds(self) -> bool:
        owner = read_owner(self.path)
        return owner is not None and owner.get("token") == self.token

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat):
            if not self.holds():
                self.lost.set()
                return
            try:
                os.utime(self.path)
            except OSError:
                self.lost.set()
                return

    def release(self) -> None:
        """Stop the heartbeat and remove the lock if it is still ours."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self.token in _HELD:
            _HELD.discard(self.token)
            if self.holds():
                self.path.unlink(missing_ok=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()
