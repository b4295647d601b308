"""Obstacles: shapes, signed distances and the paper's avoidance pipeline (paper §6).

The public namespace for obstacles; the code lives in one private module per concept:
``_shapes`` (the dataclasses and the circles that model triangles), ``_distance`` (signed
distance, containment, clearance; numpy or jittable JAX), ``_avoidance`` (push-out, paper
eqs. 16-18, and the path pipeline) and ``_detour`` (detours whose chords stay out of the
obstacles). Derivations are in docs/geometry.md.
"""

from flexgps.geometry._avoidance import (
    AvoidanceResult,
    EndpointInsideWarning,
    ObstacleError,
    avoid_obstacles,
    clear_path,
    paper_push_out,
    push_out,
)
from flexgps.geometry._detour import DetourResult, chord_clearance, follow_boundaries, run_side
from flexgps.geometry._distance import clearance, contains, signed_distance
from flexgps.geometry._shapes import (
    APPROXIMATIONS,
    Circle,
    Obstacle,
    Polygon,
    Triangle,
    approximating_circle,
    boundary,
    centroid_circle,
    circumcircle,
)

__all__ = [
    "APPROXIMATIONS",
    "AvoidanceResult",
    "Circle",
    "DetourResult",
    "EndpointInsideWarning",
    "Obstacle",
    "ObstacleError",
    "Polygon",
    "Triangle",
    "approximating_circle",
    "avoid_obstacles",
    "boundary",
    "centroid_circle",
    "chord_clearance",
    "circumcircle",
    "clear_path",
    "clearance",
    "contains",
    "follow_boundaries",
    "paper_push_out",
    "push_out",
    "run_side",
    "signed_distance",
]
