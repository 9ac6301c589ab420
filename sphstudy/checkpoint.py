"""A run's checkpoint file: the whole state of a :class:`sphstudy.loop.Run` in one .npz, written
atomically every ``numerics.checkpoint_every_s`` wall seconds, read back to resume the run bit for bit."""
from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

import numpy as np

#: layout of the file; a checkpoint of another layout is set aside and the run starts again
CHECKPOINT_FORMAT = 2


def save(path: Path, state: dict) -> None:
    """Write ``state`` (names -> arrays or scalars) to ``path`` through a temporary file and a rename."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, checkpoint_format=np.array(CHECKPOINT_FORMAT),
             **{k: np.asarray(v, dtype=float) if isinstance(v, list) else np.asarray(v) for k, v in state.items()})
    os.replace(tmp, path)


@contextlib.contextmanager
def load(path: Path):
    """The checkpoint's arrays by name (a context: the file is closed after)."""
    with np.load(Path(path)) as d:
        yield d


def checkpoint_time(path: Path) -> float | None:
    """t* of the last sample stored in a checkpoint, or None when there is none to resume from: a torn file
    is removed, one of another layout (CHECKPOINT_FORMAT) is moved to ``<name>.old-format.npz``."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path) as d:
            layout = int(d["checkpoint_format"]) if "checkpoint_format" in d else 1
            t = d["series_t"]
            last = float(t[-1]) if len(t) else 0.0
    except Exception:  # noqa: BLE001 - a torn checkpoint: start again
        path.unlink(missing_ok=True)
        return None
    if layout != CHECKPOINT_FORMAT:
        os.replace(path, path.with_name(path.stem + ".old-format.npz"))
        return None
    return last


class CheckpointWriter:
    """Observer: saves the run's state to ``path`` whenever ``every_s`` wall seconds have passed since the
    last save (or the start)."""

    def __init__(self, path: Path, every_s: float):
        self.path = Path(path)
        self.every_s = float(every_s)
        self.last = time.perf_counter()

    def on_sample(self, run):
        if time.perf_counter() - self.last > self.every_s:
            run.save_checkpoint(self.path)
            self.last = time.perf_counter()
        return None
