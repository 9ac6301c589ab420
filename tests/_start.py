"""How the fluid starts next to the channel's cylinder: the measures the start tests compare."""
import numpy as np

from sphstudy.channel import channel_layout
from sphstudy.config import derive
from sphstudy.registry import FLUID
from sphstudy.scene import relaxed_start


def nearest_to_rear(res: int, start: str, sweeps: int = 1500) -> tuple[float, float]:
    """For the channel at D/dx ``res``, h/dx 1.3, with ``numerics.fluid_start=start`` (packed where that is
    ``relaxed``): the distance of the nearest fluid to the rear surface point and the smallest gap between the
    fluid and the surface, both in dx."""
    case = derive({"scene": "channel", "resolution": res, "alpha": 1.3,
                   "numerics": {"fluid_start": start, "relax_sweeps": sweeps}})
    layout = channel_layout(case)
    relaxed_start(case, layout)
    p = layout.particles
    pos = p.pos[: p.n][p.kind[: p.n] == FLUID]
    cx, cy = case.center
    gap = (np.hypot(pos[:, 0] - cx, pos[:, 1] - cy) - case.radius).min() / case.dx
    return np.hypot(pos[:, 0] - cx - case.radius, pos[:, 1] - cy).min() / case.dx, gap
