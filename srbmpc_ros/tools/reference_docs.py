"""The reference tables of docs/parameters.md and docs/topics.md, generated from the one
place each is declared (nodes/parameters.py, nodes/topics.py). test/ros/test_reference_docs.py
checks that the committed pages are what this writes.

    python -m srbmpc_ros.tools.reference_docs --write     # regenerate after a change
"""
import argparse
import sys
from pathlib import Path

from ..nodes import parameters as P
from ..nodes.topics import TOPICS

DOCS = Path(__file__).resolve().parents[2] / 'docs'

#: node -> (parameter table, one line on it)
NODE_TABLES = {
    'sim_node': (P.SIM, 'PyBullet world, sensors, lock-step or realtime pacing'),
    'state_estimator_node': (P.ESTIMATOR, 'IMU + encoder fusion'),
    'gait_scheduler_node': (P.SCHEDULER, 'contact plan and footholds'),
    'mpc_node': (P.MPC, 'the MPC'),
    'leg_controller_node': (P.LEG_CONTROLLER, 'GRFs to joint commands, swing legs'),
    'hardware_interface_node': (P.HARDWARE, 'the CAN drives (CiA 402 or MIT) as the '
                                'executing backend on a robot'),
    'bringup': (P.BRINGUP, 'every node in one process'),
}


def _value(value) -> str:
    if value is None:
        return '(robot description)'
    if isinstance(value, str):
        return f"'{value}'" if value else "''"
    return repr(value)


def _range(param: P.Param) -> str:
    if param.choices:
        return ', '.join(f'`{c}`' if c else "`''`" for c in param.choices)
    if param.range is not None:
        return f'{param.range[0]:g} .. {param.range[1]:g}'
    return ''


def parameters_page() -> str:
    lines = ['# Parameters',
             '',
             'Generated from `srbmpc_ros/nodes/parameters.py` (`python -m '
             'srbmpc_ros.tools.reference_docs --write`); a test checks this page against the '
             'declarations. Ranges and choices are enforced by ROS (a bad value at start-up '
             'stops the node with a message; at run time it is refused with the reason). '
             'Read-only parameters shape the node (structure, rates, modes); the others are '
             'live: `ros2 param set` takes effect at the next tick. Every node also has '
             '`use_sim_time` (default true; the wiring sets false on hardware).', '']
    for node, (table, what) in NODE_TABLES.items():
        lines += [f'## {node}', '', what + '.', '',
                  '| name | type | default | range / choices | read-only | meaning |',
                  '| --- | --- | --- | --- | --- | --- |']
        for param in table:
            kind = {P.DOUBLE: 'double', P.INTEGER: 'int', P.STRING: 'string', P.BOOL: 'bool',
                    P.DOUBLES: 'double[]', P.STRINGS: 'string[]'}[param.type]
            meaning = param.description.replace('|', '/')
            lines.append(f'| `{param.name}` | {kind} | {_value(param.default)} | '
                         f'{_range(param)} | {"yes" if param.read_only else "no"} | '
                         f'{meaning} |')
        lines.append('')
    return '\n'.join(lines)


def topics_page() -> str:
    lines = ['# Topics',
             '',
             'Generated from `srbmpc_ros/nodes/topics.py`, the topic contract; message '
             'layouts (units, frames, encodings) are in `srbmpc_ros/nodes/conversions.py`. '
             'Names are relative (remap them with `-r`); `/clock` is absolute. Lock-step: '
             'every control topic is reliable. Realtime: sensor streams best effort '
             '(sensor-data QoS), control topics depth 1 (the newest wins); subscribers are '
             'best effort, so they accept reliable and best-effort publishers.', '',
             '| topic | type | published by | control loop | carries |',
             '| --- | --- | --- | --- | --- |']
    for topic in TOPICS:
        lines.append(f'| `{topic.name}` | `{topic.type}` | {", ".join(topic.publishers)} | '
                     f'{"yes" if topic.control else "no"} | {topic.meaning} |')
    lines.append('')
    return '\n'.join(lines)


PAGES = {'parameters.md': parameters_page, 'topics.md': topics_page}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--write', action='store_true', help='rewrite the pages in docs/')
    args = parser.parse_args(argv)
    stale = []
    for name, page in PAGES.items():
        path = DOCS / name
        text = page()
        if args.write:
            path.write_text(text, encoding='utf-8')
            print(f'wrote {path}')
        elif not path.is_file() or path.read_text(encoding='utf-8') != text:
            stale.append(name)
    if stale:
        print(f'out of date: {stale} (run with --write)', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
