"""Which scenarios are recorded and how each is laid on the table (docs/ROBOSUITE.md, "The map").

The three example scenarios below share the workspace [-0.4, 0.4]^2. A Panda at Lift's table
(base at world (-0.56, 0, 0.912)) holds a target at z = 0.9 to within 1.3 mm only for world
x in [-0.3, 0.2] and |y| <= 0.4 (probe.py reach); an 0.8 m square does not fit in that band
for any offset, so the map halves it: world = (-0.05, 0) + 0.5 * scenario, i.e. the workspace
covers world x in [-0.25, 0.15], y in [-0.2, 0.2], inside the reachable band with 5 cm to spare.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from scene import TableMap

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# 10 cm above the table top (0.8): clear of the table and the parked cube, and the height where
# the probe found the widest reachable band (z = 1.0 reaches less far from the base).
Z_HOLD = 0.9
TABLE_MAP = TableMap(offset=(-0.05, 0.0), z_hold=Z_HOLD, scale=0.5)
# Lift's cube, parked on the table outside the mapped workspace (world x, y).
CUBE_XY = (0.3, 0.3)


@dataclass(frozen=True)
class Scene:
    name: str
    path: str  # relative to the repository
    tmap: TableMap
    cube_xy: tuple[float, float]
    # Starts recorded after the scenario's own and the random ones (scenario coordinates).
    extra_starts: tuple[tuple[float, float], ...] = ()


# moving_obstacle: starts inside, or within 3 cm of, the box that appears at t = 4 s
# (x in [-0.05, 0.10], y in [-0.20, 0.20], in the field from t = 1.5 s): the loop must leave
# its footprint before it appears (the escape of docs/FILTERS.md, "Regions that appear"), on
# the arm. Its centre, two points inside near its edges, and two outside 2 cm from them.
MOVING_OBSTACLE_STARTS = (
    (0.025, 0.0),
    (0.0, -0.17),
    (0.08, 0.15),
    (-0.07, -0.10),
    (0.12, 0.05),
)

SCENES = [
    Scene("tabletop", "examples/tabletop.toml", TABLE_MAP, CUBE_XY),
    Scene("moving_obstacle", "examples/moving_obstacle.toml", TABLE_MAP, CUBE_XY, MOVING_OBSTACLE_STARTS),
    Scene("several_goals", "examples/several_goals.toml", TABLE_MAP, CUBE_XY),
]
