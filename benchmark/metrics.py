"""The paper's safety and traction measures, computed from what a backend reports.

* Instability I (paper III-B.2): the height of the robot centroid G, the whole robot's centre of
  mass (NESM is an energy margin, so the point is the centre of mass), over the plane A' through
  the nosings, above the height at which G rides when the robot lies flat on A' with flat flippers
  (``geometry.resting_centroid_height``; so a flat robot on the incline has I = 0).  It counts only
  while G's projection lies between the first and last nosing.  ``chassis_instability`` is the
  same height taken at the chassis frame's origin instead, which does not move with the flippers:
  a second, named reading beside the paper's.
* Projection P (paper III-B.3): the area of the robot's support polygon projected on the stair
  surface.  The support polygon is the convex hull of the track footprint: the axle lines of the
  two main tracks and of the four flippers, each widened to its track's outer edge, taken from the
  simulated body poses.  It is projected orthogonally on A' while G is over the incline (I's window) and on the
  horizontal ground or landing elsewhere.  P_max is the flat robot's footprint, (l + 2d) * width,
  so a flat robot lying on the incline has P / P_max = 1 and raised flippers lower it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from stairbench.backends.base import Pose
from stairbench.backends.geometry import resting_centroid_height
from stairbench.core.spec import Layout, RobotSpec


def _rectangle(length_from: float, length_to: float, half_width: float) -> np.ndarray:
    return np.array(
        [
            [length_from, half_width, 0.0],
            [length_from, -half_width, 0.0],
            [length_to, half_width, 0.0],
            [length_to, -half_width, 0.0],
        ]
    )


@lru_cache(maxsize=8)
def footprint_corners(robot: RobotSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corners (4, 3) of the main tracks, the front and the rear flipper pair, each in its body frame."""
    half_l = robot.track_length / 2
    main_w = robot.main_track_y + robot.track_width / 2
    flip_w = robot.flipper_track_y + robot.flipper_track_width / 2
    flipper = _rectangle(0.0, robot.flipper_length, flip_w)
    return _rectangle(-half_l, half_l, main_w), flipper, flipper


def footprint_points(robot: RobotSpec, chassis: Pose, front: Pose, rear: Pose) -> np.ndarray:
    """World corners (12, 3) of the track footprint: main tracks and both flipper pairs."""
    return np.concatenate(
        [pose.pos + local @ pose.rot.T for pose, local in zip((chassis, front, rear), footprint_corners(robot))]
    )


HORIZONTAL = np.array([1.0, 0.0])


def surface_tangent(layout: Layout, x: float) -> np.ndarray:
    """Unit (x, z) direction of the surface the robot is measured against at x."""
    return layout.incline_tangent if layout.on_incline(x) else HORIZONTAL


def convex_hull_area(points: list[tuple[float, float]]) -> float:
    """Area of the 2-D convex hull (Andrew's monotone chain); a dozen points, so plain Python is
    several times faster than a qhull call on the env's hot path."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return 0.0

    def half(seq):
        chain: list[tuple[float, float]] = []
        for q in seq:
            qx, qy = q
            while len(chain) >= 2:
                (ax, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax) * (qy - ay) - (by - ay) * (qx - ax) > 0:  # a left turn: b stays
                    break
                chain.pop()
            chain.append(q)
        return chain[:-1]

    hull = half(pts) + half(reversed(pts))
    return 0.5 * abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(hull, hull[1:] + hull[:1])))


def projected_area(points: np.ndarray, tangent: np.ndarray) -> float:
    """Area of the convex hull of world points projected on the plane spanned by tangent and y."""
    cos, sin = float(tangent[0]), float(tangent[1])
    return convex_hull_area([(x * cos + z * sin, y) for x, y, z in points.tolist()])


def projection_ratio(layout: Layout, chassis: Pose, front: Pose, rear: Pose) -> float:
    return footprint_ratio(layout, footprint_points(layout.robot, chassis, front, rear), float(chassis.pos[0]))


def footprint_ratio(layout: Layout, points: np.ndarray, x: float) -> float:
    """P / P_max from the world footprint (``footprint_points``) with G at x; the env computes the
    footprint once a step and checks it for a blow-up too."""
    return projected_area(points, surface_tangent(layout, x)) / layout.robot.p_max


def lift_over_incline(layout: Layout, point: np.ndarray, rest_height: float) -> float:
    """The height of ``point`` over A' beyond ``rest_height``, clipped at 0; 0 outside the incline window."""
    x, z = float(point[0]), float(point[2])
    if not layout.on_incline(x):
        return 0.0
    (first_x, first_z), (nx, nz) = layout.stair.nosings[0], layout.incline_normal
    return max(0.0, (x - first_x) * nx + (z - first_z) * nz - rest_height)


def instability(layout: Layout, centroid: np.ndarray) -> float:
    """I in metres at the robot's centre of mass G (see the module docstring)."""
    return lift_over_incline(layout, centroid, resting_centroid_height(layout.robot))


def chassis_instability(layout: Layout, origin: np.ndarray) -> float:
    """The same lift at the chassis frame's origin, which rides at the wheel radius when flat."""
    return lift_over_incline(layout, origin, layout.robot.wheel_radius)
