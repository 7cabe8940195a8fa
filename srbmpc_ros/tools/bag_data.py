"""A bag of the node stack (a rosbag2 folder or its .mcap) -> tools/run_data.RunData.

Reads with rosbags (no rclpy). Uses the header stamps (sim time) of:
/ground_truth/odom (truth), /mpc/reference (reference), /state_estimate (estimate), /grf
(point 0: the applied MPC forces), /ground_truth/foot_forces (measured forces and contacts:
normal force > 0), /contact_plan (point 0: planned stance), /joint_states and
/joint_commands (effort), /mpc/status (per-tick solve_ms, qp_status, safe_stance); and,
beside the bag, parameters.yaml (mpc_node mu and dt_s, sim_node slope_rad) and robot.yaml
(joints.<name>.torque_limit_nm).
"""
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import Reader
from scipy.spatial.transform import Rotation

from ..errors import ConfigError
from . import bag_types
from .run_data import (DEFAULT_MU, BodyTrack, ContactTrack, ForceTrack, RunData, SolveTrack,
                       TorqueTrack, ground_normal)
from .run_snapshot import PARAMETERS_FILE, ROBOT_FILE

TOPICS = ('/ground_truth/odom', '/mpc/reference', '/state_estimate', '/grf',
          '/ground_truth/foot_forces', '/contact_plan', '/joint_states', '/joint_commands',
          '/mpc/status')


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _body(rows) -> BodyTrack:
    rows.sort(key=lambda r: r[0])
    t = np.array([r[0] for r in rows])
    p = np.array([r[1] for r in rows])
    R = Rotation.from_quat(np.array([r[2] for r in rows])).as_matrix()
    v_body = np.array([r[3] for r in rows])
    return BodyTrack(t, p, R, np.einsum('kij,kj->ki', R, v_body), np.array([r[4] for r in rows]))


def _odometry(msg):
    pose, twist = msg.pose.pose, msg.twist.twist
    o = pose.orientation
    return (_t(msg.header.stamp), [pose.position.x, pose.position.y, pose.position.z],
            [o.x, o.y, o.z, o.w], [twist.linear.x, twist.linear.y, twist.linear.z],
            [twist.angular.x, twist.angular.y, twist.angular.z])


def _efforts(msg):
    return _t(msg.header.stamp), list(msg.name), np.asarray(msg.effort, float)


def _read(path: Path):
    """{topic: [decoded rows]} of the topics this module uses, and the bag's topic list."""
    store = bag_types.typestore()
    rows = defaultdict(list)
    with Reader(path) as reader:
        present = {c.topic: c.msgtype for c in reader.connections}
        wanted = [c for c in reader.connections if c.topic in TOPICS]
        for connection, _stamp, raw in reader.messages(connections=wanted):
            msg = store.deserialize_cdr(raw, connection.msgtype)
            topic = connection.topic
            if topic in ('/ground_truth/odom', '/mpc/reference', '/state_estimate'):
                rows[topic].append(_odometry(msg))
            elif topic in ('/grf', '/ground_truth/foot_forces'):
                if msg.points and len(msg.points[0].effort) == 12:
                    rows[topic].append((_t(msg.header.stamp), np.asarray(
                        msg.points[0].effort, float).reshape(4, 3)))
            elif topic == '/contact_plan':
                if msg.points and len(msg.points[0].positions) == 4:
                    rows[topic].append((_t(msg.header.stamp),
                                        np.asarray(msg.points[0].positions) > 0.5))
            elif topic in ('/joint_states', '/joint_commands'):
                rows[topic].append(_efforts(msg))
            elif topic == '/mpc/status':
                for status in msg.status:
                    if status.name.endswith('/tick'):
                        values = {kv.key: kv.value for kv in status.values}
                        rows[topic].append((_t(msg.header.stamp), values))
    return rows, present


def _number(text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return float('nan')


def _torques(rows, joint_order):
    rows = [r for r in rows if len(r[2]) == len(r[1]) and len(r[1]) > 0]
    if not rows:
        return None
    rows.sort(key=lambda r: r[0])
    names = tuple(joint_order) if joint_order and set(rows[0][1]) == set(joint_order) \
        else tuple(rows[0][1])
    table = []
    for _t_s, msg_names, effort in rows:
        index = {n: i for i, n in enumerate(msg_names)}
        table.append([effort[index[n]] if n in index else np.nan for n in names])
    return TorqueTrack(np.array([r[0] for r in rows]), np.array(table), names)


def _side_files(folder: Path):
    params, robot = {}, None
    if (folder / PARAMETERS_FILE).is_file():
        params = yaml.safe_load((folder / PARAMETERS_FILE).read_text()) or {}
    if (folder / ROBOT_FILE).is_file():
        robot = yaml.safe_load((folder / ROBOT_FILE).read_text())
    return params, robot


def load_bag(path) -> RunData:
    """Read a bag of the node stack; raises ConfigError when it cannot be read."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f'bag {str(path)!r} does not exist')
    folder = path if path.is_dir() else path.parent
    try:
        rows, present = _read(path)
    except (OSError, ValueError, KeyError) as err:
        raise ConfigError(f'cannot read the bag {str(path)!r}: {err}') from err
    except Exception as err:  # noqa: BLE001 (rosbags raises its own ReaderError family)
        raise ConfigError(f'cannot read the bag {str(path)!r}: {err}') from err
    data = RunData(label=f'{folder.name} (node stack bag)', source='bag')
    params, robot = _side_files(folder)
    joint_order = sorted((robot or {}).get('joints', {}),
                         key=lambda n: robot['joints'][n].get('order', 0)) if robot else []

    def absent(topic):
        return f'{topic} not in the bag' if topic not in present else f'{topic} has no message'

    for key, topic in (('truth', '/ground_truth/odom'), ('reference', '/mpc/reference'),
                       ('estimate', '/state_estimate')):
        if rows[topic]:
            setattr(data, key, _body(rows[topic]))
        else:
            data.missing[key] = absent(topic)
    for key, topic in (('grf', '/grf'), ('measured_forces', '/ground_truth/foot_forces')):
        if rows[topic]:
            rows[topic].sort(key=lambda r: r[0])
            setattr(data, key, ForceTrack(np.array([r[0] for r in rows[topic]]),
                                          np.array([r[1] for r in rows[topic]])))
        else:
            data.missing[key] = absent(topic)
    if rows['/contact_plan']:
        plan = sorted(rows['/contact_plan'], key=lambda r: r[0])
        data.plan_contact = ContactTrack(np.array([r[0] for r in plan]),
                                         np.array([r[1] for r in plan]))
    else:
        data.missing['plan_contact'] = absent('/contact_plan')
    data.torques = _torques(rows['/joint_states'], joint_order)
    if data.torques is None:
        data.missing['torques'] = absent('/joint_states')
    data.commanded_torques = _torques(rows['/joint_commands'], joint_order)
    _limits(data, robot, folder)
    _solve(data, rows['/mpc/status'], absent('/mpc/status'))
    _parameters(data, params, folder)
    if data.measured_forces is not None:      # in contact: a normal force > 0
        normal_force = data.measured_forces.forces_world @ data.ground_normal
        data.measured_contact = ContactTrack(data.measured_forces.t_s, normal_force > 0.0)
    else:
        data.missing['measured_contact'] = absent('/ground_truth/foot_forces')
    return data


def _limits(data: RunData, robot, folder: Path) -> None:
    if data.torques is None:
        return
    joints = (robot or {}).get('joints', {})
    limits = [joints.get(n, {}).get('torque_limit_nm') for n in data.torques.names]
    if robot is None or any(v is None for v in limits):
        data.missing['torque_limits'] = (f'{ROBOT_FILE} not beside the bag ({folder})'
                                         if robot is None else
                                         f'{ROBOT_FILE} has no torque_limit_nm for every joint')
        return
    data.torque_limits_nm = np.array(limits, dtype=float)


def _solve(data: RunData, rows, why: str) -> None:
    if not rows:
        data.missing['solve'] = why
        return
    rows.sort(key=lambda r: r[0])
    t = np.array([r[0] for r in rows])
    status = np.array([_number(r[1].get('qp_status', r[1].get('status'))) for r in rows])
    solve = np.array([_number(r[1].get('solve_ms')) for r in rows])
    safe = np.array([str(r[1].get('safe_stance', 'False')).lower() == 'true' for r in rows])
    data.solve = SolveTrack(t, solve, status, safe)
    periods = [_number(r[1]['tick_period_ms']) for r in rows if 'tick_period_ms' in r[1]]
    periods = [v for v in periods if np.isfinite(v) and v > 0.0]
    if periods:            # each tick's own period (per gait): the most common one
        data.tick_period_s = 1e-3 * float(np.median(periods))


def _parameters(data: RunData, params: dict, folder: Path) -> None:
    mpc = (params.get('/mpc_node') or {}).get('ros__parameters', {})
    sim = (params.get('/sim_node') or {}).get('ros__parameters', {})
    if 'mu' in mpc:
        data.mu, data.mu_source = float(mpc['mu']), 'mpc_node parameter mu'
    else:
        data.mu_source = (f'default {DEFAULT_MU} (mpc_node parameters not in '
                          f'{folder / PARAMETERS_FILE})')
    if data.tick_period_s:
        pass                                   # from mpc/status (tick_period_ms)
    elif float(mpc.get('dt_s', 0.0)) > 0.0:    # 0: each gait preset's step
        data.tick_period_s = float(mpc['dt_s'])
    elif data.solve is not None and len(data.solve.t_s) > 2:
        data.tick_period_s = float(np.median(np.diff(data.solve.t_s)))
        data.notes.append('MPC tick period from the mpc/status stamps (no tick_period_ms)')
    slope = float(sim.get('slope_rad', 0.0))
    data.ground_normal = ground_normal(slope)
