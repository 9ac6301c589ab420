"""The run lock: one holder among processes started together, a heartbeat that keeps a live lock, a
stale lock (no heartbeat, dead owner) taken over, and one computing job among four on one hash."""
import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time

import pytest

from sphstudy import runfile, store
from sphstudy.lock import RunLock, read_owner, settings

N = 4


def _contend(path, barrier, held, results):
    lock = RunLock(path, timeout=30.0, heartbeat=1.0)
    barrier.wait()
    got = lock.acquire()
    results.put((os.getpid(), got))
    held.wait()  # every process has tried before the holder lets go
    lock.release()


def test_one_of_n_processes_started_together_gets_the_lock(tmp_path):
    ctx = mp.get_context("spawn")
    barrier, held, results = ctx.Barrier(N), ctx.Barrier(N), ctx.Queue()
    path = tmp_path / "running.json"
    procs = [ctx.Process(target=_contend, args=(path, barrier, held, results)) for _ in range(N)]
    for p in procs:
        p.start()
    got = [results.get(timeout=60) for _ in range(N)]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    winners = [pid for pid, ok in got if ok]
    assert len(winners) == 1, got
    assert not path.exists()  # released by its holder
    assert not list(tmp_path.iterdir())  # no temporary or probe file left behind


HOLDER = """
import sys, time
from sphstudy.lock import RunLock
lock = RunLock(sys.argv[1], timeout=float(sys.argv[2]), heartbeat=float(sys.argv[3]))
assert lock.acquire()
print("held", flush=True)
while not lock.lost.is_set():
    time.sleep(0.05)
print("lost", flush=True)
"""


def test_heartbeat_keeps_the_lock_and_a_stopped_holder_is_taken_over(tmp_path):
    path, timeout = tmp_path / "running.json", 1.5
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(path), str(timeout), "0.2"], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        time.sleep(2 * timeout)  # older than the timeout, but its heartbeat went on
        other = RunLock(path, timeout=timeout, heartbeat=0.2)
        assert not other.acquire() and other.owner["pid"] == holder.pid
        holder.send_signal(signal.SIGSTOP)  # alive, but its heartbeat stops
        time.sleep(timeout + 0.5)
        taker = RunLock(path, timeout=timeout, heartbeat=0.2)
        assert taker.acquire() and taker.took_over["pid"] == holder.pid
        assert read_owner(path)["token"] == taker.token
        holder.send_signal(signal.SIGCONT)  # the old holder finds its lock gone and stops
        assert holder.stdout.readline().strip() == "lost"
        assert holder.wait(timeout=30) == 0
        assert taker.holds()  # the old holder did not touch the new lock
        taker.release()
        assert not path.exists()
    finally:
        if holder.poll() is None:
            holder.send_signal(signal.SIGCONT)
            holder.kill()


def _foreign_lock(path, age_s):
    path.write_text(json.dumps({"host": "another-node", "pid": 1, "started": time.time() - age_s, "token": "x"}))
    then = time.time() - age_s
    os.utime(path, (then, then))


def test_a_lock_of_another_host_counts_until_its_heartbeat_is_older_than_the_timeout(tmp_path):
    path = tmp_path / "running.json"
    _foreign_lock(path, age_s=5.0)
    fresh = RunLock(path, timeout=60.0, heartbeat=1.0)
    assert not fresh.acquire() and fresh.owner["host"] == "another-node"  # pid 1 on this host is irrelevant
    _foreign_lock(path, age_s=120.0)
    taker = RunLock(path, timeout=60.0, heartbeat=1.0)
    assert taker.acquire() and taker.took_over["host"] == "another-node"
    taker.release()


def test_a_lock_of_a_dead_process_of_this_host_is_taken_over_at_once(tmp_path):
    path = tmp_path / "running.json"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    import socket

    path.write_text(json.dumps({"host": socket.gethostname(), "pid": int(dead.stdout), "started": time.time(),
                                "token": "y"}))
    lock = RunLock(path, timeout=3600.0, heartbeat=10.0)
    assert lock.acquire() and lock.took_over["token"] == "y"
    lock.release()


@pytest.mark.parametrize("env,value,message", [
    ("SPHSTUDY_LOCK_TIMEOUT_S", "soon", "SPHSTUDY_LOCK_TIMEOUT_S='soon' is not allowed: must be a number"),
    ("SPHSTUDY_LOCK_TIMEOUT_S", "-1", "SPHSTUDY_LOCK_TIMEOUT_S='-1' is not allowed: must be a number of seconds > 0"),
    ("SPHSTUDY_LOCK_HEARTBEAT_S", "500", "SPHSTUDY_LOCK_HEARTBEAT_S=500.0 is not allowed: must be at most a third"),
])
def test_bad_lock_settings_name_the_variable(monkeypatch, env, value, message):
    monkeypatch.setenv(env, value)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace("*", r"\*")):
        settings()


def test_lock_settings_come_from_the_environment(monkeypatch):
    monkeypatch.setenv("SPHSTUDY_LOCK_TIMEOUT_S", "9")
    monkeypatch.setenv("SPHSTUDY_LOCK_HEARTBEAT_S", "3")
    assert settings() == (9.0, 3.0)
    monkeypatch.delenv("SPHSTUDY_LOCK_HEARTBEAT_S")
    assert settings() == (9.0, 3.0)  # a third of the timeout when that is below the default heartbeat


TINY = dict(resolution=8, side=6.0, re=20.0, t_end=0.6, steady={"enabled": False})


def _job(out, barrier, results):
    import contextlib
    import io as text_io

    from sphstudy import cli

    buffer = text_io.StringIO()
    barrier.wait()
    with contextlib.redirect_stdout(buffer):
        info = cli.execute({**TINY, "output": str(out), "progress": False}, label="same")
    results.put((bool(info["skipped"]), info.get("status"), buffer.getvalue()))


def test_four_jobs_on_one_hash_compute_it_once(tmp_path):
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(N), ctx.Queue()
    procs = [ctx.Process(target=_job, args=(tmp_path, barrier, results)) for _ in range(N)]
    for p in procs:
        p.start()
    got = [results.get(timeout=300) for _ in range(N)]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    computed = [log for skipped, _, log in got if not skipped]
    assert len(computed) == 1, got
    first, last = computed[0].splitlines()[0], computed[0].splitlines()[-1]
    assert first.startswith("sphstudy: cost: ") and last.startswith("sphstudy: ok "), computed[0]
    assert all(log.startswith("sphstudy: skip ") for skipped, _, log in got if skipped), got
    files = list(tmp_path.glob("runs/*/run.nc"))
    assert len(files) == 1 and store.is_current(files[0]) and runfile.read_summary(files[0])["status"] == "ok"
    assert {p.name for p in files[0].parent.iterdir()} <= {"run.nc", "config.yaml", "cd.png", "snapshots.nc"}
