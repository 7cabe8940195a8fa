"""Can a robot's legs execute a flip reference? The reference's stance forces through the leg
IK and tau = -J^T R^T f (core.leg_kinematics.stance_torques), per stance foot sample.

`python -m srbmpc_ros.tools.flip_feasibility [--robot panther] [--reference flip/...csv]`
prints, per robot, the peak torque per joint kind (ab/ad, hip, knee) against the torque
limits, the share of stance samples needing more than the limit, and the stance samples
whose IK angles leave the joint ranges (with the worst excess).
"""
import argparse
import sys

import numpy as np

from ..core.flip_maneuver import foot_centres_body
from ..core.flip_reference import FlipReference
from ..core.leg_kinematics import LegKinematics, joint_table, leg_slice, stance_torques
from ..core.robot import load_robot
from ..resources import config_path

DEFAULT_REFERENCE = 'flip/flip_twist_45.csv'


def flip_feasibility(reference: FlipReference, robot_name: str) -> dict:
    """Figures of the reference's stance samples on the robot (see the module docstring)."""
    robot = load_robot(robot_name)
    kinematics = LegKinematics.from_robot(robot)
    table = joint_table(robot)
    radius = float(robot.description.get('foot_radius_m', 0.0))
    torques, outside, unreachable, excess = [], 0, 0, np.zeros(3)
    for k in range(len(reference.t)):
        legs = np.flatnonzero(reference.contact[k])
        if legs.size == 0:
            continue
        centres = foot_centres_body(reference, k, radius)
        for leg in legs:
            if not kinematics.reachable(leg, centres[leg]):
                unreachable += 1
                continue
            q = kinematics.inverse(leg, centres[leg])
            lower, upper = table.lower_rad[leg_slice(leg)], table.upper_rad[leg_slice(leg)]
            over = np.maximum(lower - q, q - upper)
            if np.any(over > 0.0):
                outside += 1
                excess = np.maximum(excess, over)
            torques.append(np.abs(stance_torques(kinematics.jacobian(leg, q), reference.R[k],
                                                 reference.u[k, leg])))
    torques = np.array(torques)
    limit = table.torque_limit_nm[:3]
    return {'robot': robot.name, 'stance_samples': len(torques) + unreachable,
            'unreachable': unreachable, 'outside_joint_range': outside,
            'worst_range_excess_rad': np.maximum(excess, 0.0).round(3).tolist(),
            'peak_torque_nm': torques.max(axis=0).round(1).tolist(),
            'torque_limit_nm': limit.tolist(),
            'over_torque_limit_fraction': float(np.mean(np.any(torques > limit, axis=1)))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--robot', action='append', help='robot name or YAML (repeatable; '
                        'default panther and panther_flip)')
    parser.add_argument('--reference', default=DEFAULT_REFERENCE,
                        help='flip reference CSV (config-relative or a path)')
    args = parser.parse_args(argv)
    reference = FlipReference.load(config_path(args.reference))
    for name in args.robot or ['panther', 'panther_flip']:
        print(flip_feasibility(reference, name))
    return 0


if __name__ == '__main__':
    sys.exit(main())
