"""The flip's PyBullet world: the ramp of the reference and the robot at rest on it, in the
reference's initial state (core.flip_reference geometry: ramp z = x tan(alpha) for x >= 0,
flat ground for x < 0), with its legs at the IK of the reference's ramp feet."""
import numpy as np

from ..core import so3
from ..core.flip_maneuver import reference_joint_angles
from ..core.flip_reference import FlipReference
from .pybullet_world import PyBulletWorld


def reset_for_flip(world: PyBulletWorld, reference: FlipReference, friction: float) -> int:
    """Add the ramp (friction as the flat ground's) and reset the robot at the reference's
    first row: pose, velocity, joint angles from the leg IK of its feet. Returns the ramp's
    body id. Raises ConfigError if a foot is out of reach."""
    ramp = world.add_ramp(reference.alpha_rad, friction)
    q = reference_joint_angles(reference, 0, world.kinematics, world.foot_radius_m)
    world.reset(q, reference.p[0], so3.quat_from_matrix(reference.R[0]), reference.v[0],
                reference.w_body[0])
    return ramp


def self_collisions(world: PyBulletWorld, q_rad: np.ndarray, margin_m: float = 0.0) -> list:
    """Pairs of the robot's links (names) closer than margin_m at the joint angles q_rad,
    skipping a link and its parent (they touch at their joint by construction). The robot is
    reset to q_rad at its current base pose (call it on a world you reset afterwards)."""
    pb = world._pb                       # noqa: SLF001 (the world's own client)
    body = world._body                   # noqa: SLF001
    p, quat, _ = world._body_pose()      # noqa: SLF001
    world.reset(q_rad, p, quat)
    count = pb('getNumJoints', body)
    names = {-1: 'base'}
    parent = {}
    for link in range(count):
        info = pb('getJointInfo', body, link)
        names[link] = info[12].decode()
        parent[link] = info[16]
    pairs = []
    links = [-1, *range(count)]
    for i, a in enumerate(links):
        for b in links[i + 1:]:
            if parent.get(b) == a or parent.get(a) == b:
                continue
            if pb('getClosestPoints', bodyA=body, bodyB=body, distance=margin_m,
                  linkIndexA=a, linkIndexB=b):
                pairs.append((names[a], names[b]))
    return pairs

