"""Geometry shared by the safety filters and MPVI: obstacles, robot capsules, closest points."""

from pandahrc.geometry.obstacles import Capsule, Obstacle, Sphere, obstacle_from_mapping
from pandahrc.geometry.segments import closest_point_on_segment, closest_points_segment_segment

__all__ = [
    "Capsule",
    "Obstacle",
    "Sphere",
    "closest_point_on_segment",
    "closest_points_segment_segment",
    "obstacle_from_mapping",
]
