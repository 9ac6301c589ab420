"""Adaptive particle resolution: nested regions in which the particle spacing halves level by level, the particles
that change size as they cross a level's edge (Vacondio, Rogers, Stansby, Mignosa & Feldman 2013; Chiron, Oger, de
Leffe & Le Touze 2018), and a smoothing length that varies smoothly across each edge.

Level 0 is the finest, the spacing dx0 of the run's ``resolution`` and its h0; level k has 2^k that spacing.
``Regions`` gives, for each level k < levels - 1, the shapes inside which a particle must be level k or finer
(nested: the shapes of a finer level lie inside those of a coarser one); outside them all a particle is at the
coarsest level.  A particle's level is read off its mass, k = round(log2(m / m0) / 2), m0 = rho0 dx0^2.

Smoothing length (``Regions.smoothing``): a pair takes its kernel at h_ab = (h_a + h_b) / 2, and where that jumps
with the spacing the sums are not consistent: measured on a linear pressure field and a sine shear flow at D/dx 12
with h_k = 1.1 dx_k, the pressure gradient is 48 % off (rms) and the Laplacian 69 % in the band where the levels
meet.  So a level-k particle's h rises from h_k deep inside its shapes to 2 h_k = h_k+1 at their edge, over
``blend`` 2^k (a smoothstep in the depth below the edge): next to the edge both levels' particles carry the coarse
h, which both lattices resolve, and the sums are consistent again.

Split (a FLUID particle one level too coarse): four daughters on the corners of a square of side dx_p / 2 centred
on the parent (dx_p = sqrt(m / rho), the parent's spacing), so that a parent on its lattice leaves daughters on
the finer lattice; each takes a quarter of the mass and the parent's velocity and density.  Mass, momentum and the
centre of mass are conserved exactly (a quarter is exact in binary floating point).

Merge (FLUID particles one level too fine): four of one kind and level in the same cell of the coarser level's
lattice (cells 2 dx_k wide from the box's corner) become one at their centre of mass with the sum of their masses,
their mass-weighted velocity and the density that keeps their volume, rho = sum m / sum (m / rho).  Mass is
conserved exactly and momentum to round-off.  Fewer than four in a cell wait: the pair terms take h_ab between
particles of any two levels (sphstudy.solver.numba.step.pair_sums), so a fine particle in a coarse region is still a
consistent particle until three more of its level join it.

Density: the continuity equation, as on one lattice; with ``reinit_every`` > 0, every ``reinit_every`` steps the
settled coarse particles (of a level k >= 1, outside every blend of h, more than one blend beyond the finer
level's shapes) take the summation density rho_a = sum_b m_b W(r_ab, h_ab) over every live neighbour (Monaghan
1992), divided by the lattice's own kernel sum.  With the
continuity density alone and the plain shift the coarse lattice packed tighter than its particles' volumes say
(sum_b V_b W_ab rose from 1.001 to 1.006 with two levels by t* 30 at D/dx 20, 1.002 on one lattice), and the
base case's Cd fell 0.9-3 % below the uniform run's; most of that was the shift's smooth drift, which the modern
bundle's shift less its mean removes (numerics.shift_mean; sphstudy.solver.shifting.remove_shift_mean).  The
blend bands are left to continuity: their kernel sum is 1-1.5 % low at the start, and a summation density there
took Cd 1.8 % above.  The reset is abrupt and the summation density carries the arrangement's particle-scale
noise, so the force is far noisier with it (off by default).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import BOUNDARY, DEAD, FLUID


@dataclass(frozen=True)
class Regions:
    """The refinement regions: ``levels`` (1: one spacing everywhere), ``dx0`` the spacing of level 0, and per
    finer level k = 0 .. levels - 2 its shapes, ``circles[k]`` as (x, y, radius) and ``boxes[k]`` as
    (x0, y0, x1, y1), in the box's lengths; ``blend`` and ``rho0`` set the smoothing length (module docstring)."""

    levels: int
    dx0: float
    circles: tuple = ()
    boxes: tuple = ()
    blend: float = 0.0  # width over which a level-0 particle's h rises to 2 h0 below its shapes' edge (2^k at level k)
    rho0: float = 1.0
    reinit_every: int = 0  # steps between two summation densities of the settled coarse particles (0: never)

    def __post_init__(self):
        if not 1 <= self.levels <= 5:
            raise ValueError(f"refinement levels={self.levels}: allowed 1 to 5")
        for name in ("circles", "boxes"):
            if len(getattr(self, name)) not in (0, self.levels - 1):
                raise ValueError(f"refinement {name}: one tuple of shapes per finer level ({self.levels - 1}), got "
                                 f"{len(getattr(self, name))}")

    def target_levels(self, pos: np.ndarray) -> np.ndarray:
        """The level each position must have: the finest k whose shapes hold it, else levels - 1."""
        target = np.full(pos.shape[0], self.levels - 1, dtype=np.int64)
        for k in range(self.levels - 2, -1, -1):
            inside = np.zeros(pos.shape[0], dtype=bool)
            for x, y, r in self.circles[k] if self.circles else ():
                inside |= (pos[:, 0] - x) ** 2 + (pos[:, 1] - y) ** 2 < r * r
            for x0, y0, x1, y1 in self.boxes[k] if self.boxes else ():
                inside |= (pos[:, 0] >= x0) & (pos[:, 0] < x1) & (pos[:, 1] >= y0) & (pos[:, 1] < y1)
            target[inside] = k
        return target


    def depth(self, pos: np.ndarray, k: int) -> np.ndarray:
        """How far each position lies inside level k's shapes (negative outside; a box's outside distance is its
        largest axis distance)."""
        depth = np.full(pos.shape[0], -np.inf)
        for x, y, r in self.circles[k] if self.circles else ():
            depth = np.maximum(depth, r - np.hypot(pos[:, 0] - x, pos[:, 1] - y))
        for x0, y0, x1, y1 in self.boxes[k] if self.boxes else ():
            inside = np.minimum(np.minimum(pos[:, 0] - x0, x1 - pos[:, 0]), np.minimum(pos[:, 1] - y0, y1 - pos[:, 1]))
            depth = np.maximum(depth, inside)
        return depth

    def smoothing(self, pos: np.ndarray, levels: np.ndarray, h0: float) -> np.ndarray:
        """h of particles of these levels at these positions: h_k (1 + s), s a smoothstep from 1 at the edge of
        level k's shapes (and beyond it) to 0 at ``blend`` 2^k inside; the coarsest level's h is h_(levels-1)."""
        h = h0 * np.exp2(levels.astype(float))
        if self.blend <= 0.0:
            return h
        for k in range(self.levels - 1):
            rows = np.flatnonzero(levels == k)
            if rows.size:
                t = np.clip(self.depth(pos[rows], k) / (self.blend * 2.0 ** k), 0.0, 1.0)
                h[rows] *= 2.0 - t * t * (3.0 - 2.0 * t)
        return h

    def set_smoothing(self, p, h0: float) -> None:
        """Each live non-boundary particle's h from its level and position (``smoothing``); the boundary keeps its."""
        rows = np.flatnonzero((p.kind[: p.n] != DEAD) & (p.kind[: p.n] != BOUNDARY))
        p.h[rows] = self.smoothing(p.pos[rows], self.levels_of(p.mass[rows]), h0)

    def settled_coarse(self, pos: np.ndarray, levels: np.ndarray, h: np.ndarray, h0: float) -> np.ndarray:
        """Which particles take the summation density (module docstring): of a level k >= 1, on their level's own
        h (outside every blend) and more than one blend of level k - 1 beyond that level's shapes."""
        settled = (levels >= 1) & np.isclose(h, h0 * np.exp2(levels.astype(float)), rtol=1e-9, atol=0.0)
        for k in range(1, self.levels):
            rows = np.flatnonzero(settled & (levels == k))
            if rows.size:
                settled[rows] = self.depth(pos[rows], k - 1) < -self.blend * 2.0 ** (k - 1)
        return settled

    def levels_of(self, mass: np.ndarray) -> np.ndarray:
        """Level of each mass: round(log2(m / m0) / 2), m0 = rho0 dx0^2, between 0 and levels - 1."""
        level = np.rint(0.5 * np.log2(mass / (self.rho0 * self.dx0 * self.dx0))).astype(np.int64)
        return np.clip(level, 0, self.levels - 1)


def _wrap(pos: np.ndarray, lo: np.ndarray, length: np.ndarray, periodic: np.ndarray) -> None:
    for d in range(2):
        if periodic[d]:
            pos[:, d] = lo[d] + np.mod(pos[:, d] - lo[d], length[d])


#: the corners of the daughters' square, in units of dx_p / 4
_CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])


def split_rows(p, rows: np.ndarray, extra: dict, lo, length, periodic) -> None:
    """Split each particle of ``rows`` into four (module docstring): the parent's row takes the first daughter,
    three new rows at p.n onwards the others.  ``extra``: per-particle arrays besides the particles' (the solver's),
    whose new rows copy the parent's.  The caller has made room for 3 len(rows) rows."""
    if rows.size == 0:
        return
    n0, count = p.n, rows.size
    new = n0 + np.arange(3 * count)
    parent = np.repeat(rows, 3)
    quarter = 0.25 * np.sqrt(p.mass[rows] / p.rho[rows])
    for name in p.FIELDS:
        arr = getattr(p, name)
        arr[new] = arr[parent]
    for arr in extra.values():
        arr[new] = arr[parent]
    centre = p.pos[rows].copy()
    p.pos[rows] = centre + _CORNERS[0] * quarter[:, None]
    offsets = np.tile(_CORNERS[1:], (count, 1)) * np.repeat(quarter, 3)[:, None]
    p.pos[new] = np.repeat(centre, 3, axis=0) + offsets
    for target in (rows, new):
        p.mass[target] = 0.25 * p.mass[target]
    p.n = n0 + 3 * count
    for target in (rows, new):
        block = p.pos[target]
        _wrap(block, lo, length, periodic)
        p.pos[target] = block


def merge_groups(p, groups: np.ndarray, extra: dict, lo, length, periodic) -> None:
    """Merge each row of ``groups`` (shape (g, 4), particle rows of one level in one coarse cell) into its first
    row (module docstring); the other three become DEAD (the run compacts them away).  Vectors of ``extra`` take
    the mass-weighted mean, scalars the first row's."""
    if groups.size == 0:
        return
    first = groups[:, 0]
    m = p.mass[groups]
    total = m.sum(axis=1)
    weight = m / total[:, None]
    # the group's positions relative to its first row, unwrapped across a periodic edge
    rel = p.pos[groups] - p.pos[first][:, None, :]
    for d in range(2):
        if periodic[d]:
            rel[..., d] -= length[d] * np.rint(rel[..., d] / length[d])
    centre = p.pos[first] + (weight[..., None] * rel).sum(axis=1)
    momentum = (m[..., None] * p.vel[groups]).sum(axis=1)
    volume = (m / p.rho[groups]).sum(axis=1)
    for arr in extra.values():
        if arr.ndim == 2:
            arr[first] = (weight[..., None] * arr[groups]).sum(axis=1)
    _wrap(centre, lo, length, periodic)
    p.pos[first] = centre
    p.vel[first] = momentum / total[:, None]
    p.mass[first] = total
    p.rho[first] = total / volume
    rest = groups[:, 1:].ravel()
    p.kind[rest] = DEAD
    p.body[rest] = False


def merge_candidates(p, rows: np.ndarray, levels: np.ndarray, dx0: float, lo) -> np.ndarray:
    """Groups of four of ``rows`` (particles that must coarsen) of one kind and level in one cell of the next coarser
    lattice (cells 2 dx_k wide from ``lo``), shape (g, 4); the rest of each cell waits."""
    if rows.size < 4:
        return np.zeros((0, 4), dtype=np.int64)
    lev = levels[rows]
    width = 2.0 * dx0 * np.exp2(lev)
    ix = np.floor((p.pos[rows, 0] - lo[0]) / width).astype(np.int64)
    iy = np.floor((p.pos[rows, 1] - lo[1]) / width).astype(np.int64)
    kind = p.kind[rows].astype(np.int64)  # a cell across a buffer's threshold merges neither side
    order = np.lexsort((rows, iy, ix, lev, kind))
    key = np.stack([kind[order], lev[order], ix[order], iy[order]], axis=1)
    start = np.r_[0, np.flatnonzero(np.any(key[1:] != key[:-1], axis=1)) + 1]
    counts = np.diff(np.r_[start, len(order)])
    groups = [rows[order[s: s + 4 * (c // 4)]].reshape(-1, 4) for s, c in zip(start, counts, strict=True) if c >= 4]
    return np.concatenate(groups) if groups else np.zeros((0, 4), dtype=np.int64)


def stray_groups(p, rows: np.ndarray, levels: np.ndarray, regions: Regions, taken: np.ndarray, length,
                 periodic) -> np.ndarray:
    """Groups of four among ``rows`` (particles that must coarsen) that the lattice cells of ``merge_candidates``
    left alone (``taken`` False): a particle more than one coarser spacing 2 dx_k beyond its level's edge takes the
    three nearest of its kind and level within two such spacings, deepest first, shape (g, 4).  Without it the
    fine particles that a wake carries out of their level one by one never meet three others in one cell: they
    spread over the coarse region, each with a coarse particle's h on a quarter of its volume, and pair there
    (three levels at D/dx 16: 1 % of the fluid clumped by t* 5.7)."""
    left = rows[~taken[rows]]
    out = []
    lev = levels[left]
    kind = p.kind[left]
    for k in np.unique(lev):
        width = 2.0 * regions.dx0 * 2.0 ** k
        for kd in np.unique(kind[lev == k]):
            cand = left[(lev == k) & (kind == kd)]
            if cand.size < 4:
                continue
            beyond = -regions.depth(p.pos[cand], int(k))
            deep = np.flatnonzero(beyond > width)
            if deep.size == 0:
                continue
            deep = deep[np.argsort(-beyond[deep], kind="stable")]
            rel = p.pos[cand[deep]][:, None, :] - p.pos[cand][None, :, :]
            for d in range(2):
                if periodic[d]:
                    rel[..., d] -= length[d] * np.rint(rel[..., d] / length[d])
            dist = np.hypot(rel[..., 0], rel[..., 1])
            dist[np.arange(deep.size), deep] = np.inf
            free = np.ones(cand.size, dtype=bool)
            for i, a in enumerate(deep):
                if not free[a]:
                    continue
                near = np.flatnonzero(free & (dist[i] < 2.0 * width))
                if near.size < 3:
                    continue
                mates = near[np.argsort(dist[i, near], kind="stable")[:3]]
                free[a] = False
                free[mates] = False
                out.append(cand[np.r_[a, mates]])
    return np.array(out, dtype=np.int64).reshape(-1, 4)


def fluid_levels(p, regions: Regions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, levels, target levels) of the FLUID particles: their level and the level their position needs, what
    ``daughters_needed`` and ``refine`` read, computed once a step for both."""
    fluid = np.flatnonzero(p.kind[: p.n] == FLUID)
    return fluid, regions.levels_of(p.mass[fluid]), regions.target_levels(p.pos[fluid])


def refine(p, regions: Regions, h0: float, extra: dict, lo, length, periodic, found=None) -> tuple[int, int]:
    """One pass of split and merge over the FLUID particles: those coarser than their position's level split,
    those finer merge in fours (module docstring); then every particle's h from its level and position.  ``p``
    must have room for the daughters (``daughters_needed``); ``found``: ``fluid_levels`` of p, if the caller has
    them.  Returns (splits, merges)."""
    n = p.n
    fluid, fluid_level, target = fluid_levels(p, regions) if found is None else found
    levels = np.zeros(n, dtype=np.int64)
    levels[fluid] = fluid_level
    coarse = fluid[fluid_level > target]
    fine = fluid[fluid_level < target]
    groups = merge_candidates(p, fine, levels, regions.dx0, lo)
    taken = np.zeros(n, dtype=bool)
    taken[groups.ravel()] = True
    groups = np.concatenate([groups, stray_groups(p, fine, levels, regions, taken, length, periodic)])
    merge_groups(p, groups, extra, lo, length, periodic)
    split_rows(p, coarse, extra, lo, length, periodic)
    regions.set_smoothing(p, h0)
    return int(coarse.size), int(groups.shape[0])


def coarsen(p, regions: Regions, h0: float, lo) -> None:
    """Start a refined run from the finest lattice (every live row of mass m0): level by level, four sites of level
    k in one cell of the next coarser lattice (cells 2 dx_k wide from ``lo``, the lattice's corner) merge where each
    lies outside level k's shapes, so the coarser lattice is again a lattice; boundary rows stay.  DEAD rows are
    dropped, and every particle takes the h of its level and position."""
    no_wrap = np.zeros(2, dtype=bool)
    for k in range(regions.levels - 1):
        live = np.flatnonzero((p.kind[: p.n] != DEAD) & (p.kind[: p.n] != BOUNDARY))
        levels = np.zeros(p.n, dtype=np.int64)
        levels[live] = regions.levels_of(p.mass[live])
        rows = live[(levels[live] == k) & (regions.target_levels(p.pos[live]) > k)]
        merge_groups(p, merge_candidates(p, rows, levels, regions.dx0, lo), {}, lo, np.ones(2), no_wrap)
        p.compact(p.kind[: p.n] != DEAD)
    regions.set_smoothing(p, h0)


def daughters_needed(p, regions: Regions, found=None) -> int:
    """Rows the next ``refine`` appends: three per FLUID particle coarser than its position's level (``found``:
    ``fluid_levels`` of p, if the caller has them)."""
    _fluid, level, target = fluid_levels(p, regions) if found is None else found
    return 3 * int(np.count_nonzero(level > target))


def level_counts(p, regions: Regions) -> np.ndarray:
    """Live non-boundary particles per level (0 the finest)."""
    rows = (p.kind[: p.n] != DEAD) & (p.kind[: p.n] != BOUNDARY)
    return np.bincount(regions.levels_of(p.mass[: p.n][rows]), minlength=regions.levels)

