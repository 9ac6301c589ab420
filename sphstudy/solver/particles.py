"""The particle set of a run: a structure of arrays with spare rows, and the box it lives in."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import DEAD


@dataclass(frozen=True)
class Box:
    """Rectangular region [lo, lo + length]; periodic axes wrap with period ``length``."""

    lo: tuple[float, float]
    length: tuple[float, float]
    periodic: tuple[bool, bool]


@dataclass
class Particles:
    """Structure of arrays with spare capacity; rows >= n are unused."""

    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    normal: np.ndarray = None  # outward surface normal of BOUNDARY particles
    depth: np.ndarray = None  # depth of BOUNDARY particles below the surface
    body: np.ndarray = None  # True for particles whose force is reported (the cylinder)
    h: np.ndarray = None  # smoothing length of each particle (refinement); 0 takes the run's h
    n: int = -1

    def __post_init__(self):
        cap = self.pos.shape[0]
        if self.n < 0:
            self.n = cap
        if self.normal is None:
            self.normal = np.zeros((cap, 2))
        if self.depth is None:
            self.depth = np.zeros(cap)
        if self.body is None:
            self.body = np.zeros(cap, dtype=bool)
        if self.h is None:
            self.h = np.zeros(cap)
        self.kind = self.kind.astype(np.int8)

    @classmethod
    def concat(cls, *parts: Particles, spare: float = 0.0) -> Particles:
        n = sum(p.n for p in parts)
        cap = n + int(spare * n)
        names = cls.FIELDS
        arrays = {}
        for name in names:
            first = getattr(parts[0], name)
            out = np.zeros((cap,) + first.shape[1:], dtype=first.dtype)
            if name == "kind":
                out[:] = DEAD
            out[:n] = np.concatenate([getattr(p, name)[: p.n] for p in parts])
            arrays[name] = out
        return cls(n=n, **arrays)

    def ensure_capacity(self, extra: int) -> None:
        cap = self.pos.shape[0]
        if self.n + extra <= cap:
            return
        new_cap = int((self.n + extra) * 1.25) + 16
        for name in self.FIELDS:
            old = getattr(self, name)
            new = np.zeros((new_cap,) + old.shape[1:], dtype=old.dtype)
            if name == "kind":
                new[:] = DEAD
            new[:cap] = old
            setattr(self, name, new)

    FIELDS = ("pos", "vel", "rho", "mass", "kind", "normal", "depth", "body", "h")

    def compact(self, keep: np.ndarray) -> None:
        """Drop the rows where ``keep`` (over the first n rows) is False; every field of a freed row is
        reset (kind DEAD, no wall normal, depth or body flag), so nothing stale is read if it is reused."""
        n, m = self.n, int(np.count_nonzero(keep))
        for name in self.FIELDS:
            arr = getattr(self, name)
            arr[:m] = arr[:n][keep]
            arr[m:n] = DEAD if name == "kind" else 0
        self.n = m

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind[: self.n] == kind))
