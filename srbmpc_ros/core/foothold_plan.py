"""Footholds for the gait scheduler from the estimated state and the velocity command.

For each leg: its shoulder (the point above the nominal foothold: the hip moved by the ab/ad
offset, `nominal_feet_m` x, y) where it will be at its next touchdown (now + time to
touchdown x commanded velocity), moved by the Raibert/capture-point offset (core.footholds)
and projected on the ground. Using the hip itself would narrow the stance by twice the ab/ad
offset (12 cm on the Mini Cheetah). The commanded velocity is turned into the world frame with the
estimated heading (the scheduler has no integrated reference of its own). Pure numpy.
"""
import numpy as np

from . import so3
from .footholds import Ground, hips_world, raibert_foothold
from .gait import Gait
from .reference import Command
from .robot import RobotModel


def commanded_velocity_world(R_world_body: np.ndarray, command: Command) -> np.ndarray:
    """(3,) world-frame velocity of a heading-frame command (vx, vy) at the body's yaw."""
    yaw = so3.yaw_of(R_world_body)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * command.vx - s * command.vy, s * command.vx + c * command.vy, 0.0])


def plan_footholds(robot: RobotModel, gait: Gait, ground: Ground, t_s: float,
                   p_world: np.ndarray, v_world: np.ndarray, R_world_body: np.ndarray,
                   command: Command) -> np.ndarray:
    """(4, 3) ground points (world) of each leg's next touchdown (a stance leg: the
    touchdown after its coming swing, i.e. the point under its hip ahead by the stance)."""
    v_des = commanded_velocity_world(R_world_body, command)
    shoulders_body = robot.nominal_feet_body.copy()
    shoulders_body[:, 2] = robot.hip_positions_body[:, 2]
    hips = hips_world(np.asarray(p_world, float), np.asarray(R_world_body, float),
                      shoulders_body)
    lead = gait.time_to_touchdown(t_s)
    points = np.empty((4, 3))
    for i in range(4):
        points[i] = ground.project(raibert_foothold(
            hips[i] + lead[i] * v_des, np.asarray(v_world, float), v_des, gait.stance_s,
            command.height_m, robot.gravity_mps2, gait.foothold_gain))
    return points
