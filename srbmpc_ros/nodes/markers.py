"""What RViz / Foxglove show of an MPC tick: visualization_msgs/MarkerArray of the GRF arrows
at the feet, the footholds, the contact state of each foot and its friction pyramid, and the
predicted body path as nav_msgs/Path. Built only when someone subscribes, at <= 10 Hz
(mpc_node), so they cost the control loop nothing otherwise. Frame: odom (world)."""
from typing import Sequence

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from visualization_msgs.msg import Marker, MarkerArray

from ..core import so3
from . import conversions as cv

#: newtons per metre of arrow (the robot weighs ~54 N: a stance arrow ~0.27 m)
FORCE_SCALE_N_PER_M = 100.0
_NS = ('grf', 'foothold', 'contact', 'friction')


def _point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _marker(t_ns: int, ns: str, index: int, kind: int, rgba) -> Marker:
    m = Marker()
    m.header.stamp = cv.to_stamp(t_ns)
    m.header.frame_id = cv.ODOM_FRAME
    m.ns, m.id, m.type, m.action = ns, index, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in rgba)
    m.lifetime.nanosec = 300_000_000           # gone when the MPC stops ticking
    return m


def tick_markers(t_ns: int, feet_world: np.ndarray, forces_world: np.ndarray,
                 contact: Sequence[bool], footholds_world: np.ndarray, mu: float,
                 normals_world: np.ndarray = None) -> MarkerArray:
    """feet, forces, footholds (4, 3) world; contact (4,); friction pyramid half-angle
    atan(mu) about each foot's normal (default +z)."""
    normals = np.tile([0.0, 0.0, 1.0], (4, 1)) if normals_world is None else normals_world
    array = MarkerArray()
    for i in range(4):
        down = bool(contact[i])
        arrow = _marker(t_ns, 'grf', i, Marker.ARROW, (0.9, 0.3, 0.1, 1.0))
        arrow.points = [_point(feet_world[i]),
                        _point(feet_world[i] + forces_world[i] / FORCE_SCALE_N_PER_M)]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.01, 0.02, 0.03
        hold = _marker(t_ns, 'foothold', i, Marker.SPHERE, (0.2, 0.4, 1.0, 0.8))
        hold.pose.position = _point(footholds_world[i])
        hold.scale.x = hold.scale.y = hold.scale.z = 0.03
        state = _marker(t_ns, 'contact', i, Marker.SPHERE,
                        (0.1, 0.8, 0.2, 1.0) if down else (0.6, 0.6, 0.6, 0.5))
        state.pose.position = _point(feet_world[i])
        state.scale.x = state.scale.y = state.scale.z = 0.025
        cone = _marker(t_ns, 'friction', i, Marker.LINE_LIST, (0.9, 0.9, 0.2, 0.6))
        cone.scale.x = 0.003
        n = normals[i] / np.linalg.norm(normals[i])
        t1 = so3.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = so3.cross(n, t1)
        height = 0.08
        for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1)):    # the four pyramid edges
            edge = feet_world[i] + height * (n + mu * (a * t1 + b * t2))
            cone.points += [_point(feet_world[i]), _point(edge)]
        array.markers += [arrow, hold, state] + ([cone] if down else [])
    return array


def predicted_path(t_ns: int, step_ns: int, positions_world: np.ndarray,
                   rotations: np.ndarray) -> Path:
    """The predicted body poses (N, 3) / (N, 3, 3) of the horizon, stamped at their times."""
    path = Path()
    path.header.stamp = cv.to_stamp(t_ns)
    path.header.frame_id = cv.ODOM_FRAME
    for k, (p, R) in enumerate(zip(positions_world, rotations)):
        pose = PoseStamped()
        pose.header.stamp = cv.to_stamp(t_ns + (k + 1) * step_ns)
        pose.header.frame_id = cv.ODOM_FRAME
        pose.pose.position = _point(p)
        q = so3.quat_from_matrix(R)
        pose.pose.orientation.x, pose.pose.orientation.y = float(q[0]), float(q[1])
        pose.pose.orientation.z, pose.pose.orientation.w = float(q[2]), float(q[3])
        path.poses.append(pose)
    return path
