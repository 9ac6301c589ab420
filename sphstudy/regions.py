"""The refinement regions of a run (``refinement.*``, sphstudy.schema.Refinement): checked before any compute, and
laid out around the cylinder as the solver's sphstudy.solver.refinement.Regions.

Level k's shapes are a circle of radius ``radius + k growth`` around the body's centre and a box over the near
wake, from ``k growth`` upstream of the centre to ``wake_length + k growth`` downstream, ``wake_width + 2 k growth``
high: each coarser level's shapes hold the finer ones'.  The buffers hold whole layers of the coarsest spacing, so
that a buffer particle's support is covered as at one spacing: they reach outward beyond the domain's ends, the
thresholds staying where one spacing puts them, so that a refined run's fluid is the uniform run's.  In the channel
the walls are laid at the far field's spacing, and the regions stay one coarse kernel support clear of them."""
from __future__ import annotations

import math

from .solver.refinement import Regions

#: what refinement needs of the rest of the run: (parameter, the values that refuse it, why)
REFUSED = (
    ("backend", ("cuda",), "the device step has one smoothing length; use backend=numba or refinement.levels=1"),
    ("integrator", ("paper",), "the split particles carry the last right-hand side into kick-drift-kick's first "
                               "kick; modified Verlet's history is not split: use integrator=kdk"),
    ("regularisation", ("tvf",), "the transport-velocity walk takes one smoothing length; use shift or none"),
    ("numerics.shifting", ("fickian",), "the Fickian shift's walk takes one smoothing length; use "
                                        "regularisation=shift"),
    ("numerics.density_filter", ("summation", "shepard"), "the kernel-sum filter walks one smoothing length; use "
                                                          "none or density=delta"),
    ("numerics.kernel_correction", ("all",), "the corrected gradients take one smoothing length; use none"),
    ("numerics.body_density", ("fluid_average",), "the fluid average takes one smoothing length; use continuity"),
)


def coarsening(config: dict) -> int:
    """The far field's spacing in dx: 2^(levels - 1)."""
    return 2 ** (int(config.get("refinement", {}).get("levels", 1)) - 1)


def _value(config: dict, dotted: str):
    section, _, key = dotted.rpartition(".")
    return (config[section] if section else config).get(key)


def _tiles(length: float, resolution: int, coarse: int) -> bool:
    """Whether ``length`` (in D) at ``resolution`` is a whole number of coarsest spacings (``coarse`` dx)."""
    sites = length * resolution
    return abs(sites - round(sites)) <= 1e-6 and round(sites) % coarse == 0


def _tiling_resolutions(lengths, coarse: int, resolution: int, levels: int) -> str:
    """The nearest resolutions below and above ``resolution`` at which each of ``lengths`` (in D) ``_tiles``, as
    words for the refusal."""
    def tiles(res):
        return all(_tiles(x, res, coarse) for x in lengths)

    below = next((r for r in range(resolution - 1, 0, -1) if tiles(r)), None)
    above = next((r for r in range(resolution + 1, 2 * resolution + 100 * coarse) if tiles(r)), None)
    near = [str(r) for r in (below, above) if r is not None]
    return f"the nearest resolutions that tile {levels} levels exactly: {' and '.join(near)}" if near else \
        f"no resolution up to {2 * resolution + 100 * coarse} tiles {levels} levels exactly"


def check_refinement(config: dict, resolution: int, buffer_layers: int, support_over_dx: float, error) -> None:
    """Raise ``error(parameter, value, allowed)`` where the refinement cannot run with the rest of ``config`` (a
    validated dict but for this section): a piece it cannot carry (``REFUSED``), a lattice the coarsest spacing does
    not tile, or a region that reaches a buffer or the domain's edge."""
    ref = config["refinement"]
    levels = ref["levels"]
    if isinstance(levels, bool) or not isinstance(levels, int) or not 1 <= levels <= 4:
        raise error("refinement.levels", levels, "a whole number from 1 (one spacing) to 4")
    every = ref["reinit_every"]
    if isinstance(every, bool) or not isinstance(every, int) or every < 0:
        raise error("refinement.reinit_every", every, "a whole number of steps >= 0 (0: never)")
    for key, lo in (("radius", 0.5), ("wake_length", 0.0), ("wake_width", 0.0), ("growth", 0.0)):
        value = ref[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < lo:
            raise error(f"refinement.{key}", value, f"a length in D >= {lo:g}")
    if levels == 1:
        return
    for parameter, refused, why in REFUSED:
        if parameter == "numerics.density_filter" and config["density"] != "paper":
            continue  # the filter acts on the paper's density only
        if _value(config, parameter) in refused:
            raise error(parameter, _value(config, parameter), f"refinement.levels={levels} {why}")
    coarse = 2 ** (levels - 1)
    support = support_over_dx / resolution
    if ref["radius"] < 0.5 + 3.0 * support:
        raise error("refinement.radius", ref["radius"], f"the finest level must hold the body, one kernel support of "
                    f"fluid at h0 around it and the blend of h to the next level (two supports): >= "
                    f"{0.5 + 3.0 * support:.3f} D")
    channel = config["scene"] == "channel"
    if channel:
        ch = config["channel"]
        fluid_x, width = float(ch["length"]), float(ch["height"])
        xc, yc = buffer_layers / resolution + float(ch["x"]), float(ch["y"])
    else:
        fluid_x = float(config["side"])
        width = fluid_x if config["domain"] == "square" else fluid_x / 2.0
        xc, yc = fluid_x / 2.0 - float(config["shift"]), width / 2.0
    for length in (fluid_x, width):
        if not _tiles(length, resolution, coarse):
            what = ("channel.length and channel.height" if channel else "side") + " times resolution"
            raise error("resolution", resolution, f"the coarsest spacing ({coarse} dx) must tile the domain: {what} "
                        f"({length * resolution:g} sites) a whole multiple of {coarse}; "
                        f"{_tiling_resolutions((fluid_x, width), coarse, resolution, levels)}")
    far_support = support * coarse
    buffer = buffer_layers / resolution  # the thresholds; the buffers reach outward (sphstudy.scene.extension_cells)
    total_x = fluid_x + 2.0 * buffer if channel else fluid_x
    grow = (levels - 2) * ref["growth"]
    x_lo = xc - max(ref["radius"], 0.0) - grow
    x_hi = xc + max(ref["radius"], ref["wake_length"]) + grow
    y_half = max(ref["radius"], 0.5 * ref["wake_width"]) + grow
    if x_lo - far_support < buffer - 1e-12 or x_hi + far_support > total_x - buffer + 1e-12:
        raise error("refinement.radius" if x_lo - far_support < buffer else "refinement.wake_length",
                    ref["radius"] if x_lo - far_support < buffer else ref["wake_length"],
                    f"the refined regions reach x = {x_lo:.3f} to {x_hi:.3f} D; with one coarse kernel support "
                    f"({far_support:.3f} D) they must stay clear of the buffers' thresholds at {buffer:.3f} and "
                    f"{total_x - buffer:.3f} D")
    key = "refinement.radius" if ref["radius"] >= 0.5 * ref["wake_width"] else "refinement.wake_width"
    if channel and min(yc, width - yc) - y_half - far_support < -1e-12:
        # the walls are laid at the far field's spacing (sphstudy.channel): only far-field particles may meet them
        raise error(key, ref[key.split(".")[1]], f"the refined regions reach {y_half:.3f} D to either side of the "
                    f"body; with one coarse kernel support ({far_support:.3f} D) they must stay clear of the walls, "
                    f"{yc:.3f} and {width - yc:.3f} D from its centre")
    if not channel and yc - y_half - far_support < -1e-12:
        raise error("refinement.wake_width", ref["wake_width"], f"the refined regions reach {y_half:.3f} D to either "
                    f"side of the body; with one coarse kernel support ({far_support:.3f} D) the domain's half width "
                    f"({yc:.3f} D) must hold them")


def case_regions(case) -> Regions | None:
    """The run's regions around its body (module docstring), None with one level."""
    ref = case.config.get("refinement", {})
    levels = int(ref.get("levels", 1))
    if levels == 1:
        return None
    cx, cy = case.center
    d = case.diameter
    circles, boxes = [], []
    for k in range(levels - 1):
        grow = k * ref["growth"] * d
        circles.append(((cx, cy, ref["radius"] * d + grow),))
        half = 0.5 * ref["wake_width"] * d + grow
        boxes.append(((cx - grow, cy - half, cx + ref["wake_length"] * d + grow, cy + half),))
    # h blends to the next level's over one kernel support of it (sphstudy.solver.refinement's docstring)
    return Regions(levels=levels, dx0=case.dx, circles=tuple(circles), boxes=tuple(boxes), blend=2.0 * case.support,
                   rho0=case.rho0, reinit_every=int(ref.get("reinit_every", 0)))
