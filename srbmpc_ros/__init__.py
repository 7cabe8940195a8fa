"""srbmpc_ros: SO(3) single-rigid-body MPC for quadrupeds (Ding, Pandala and Park, ICRA 2019).

`srbmpc_ros.core` is pure math (numpy, scipy, osqp); `srbmpc_ros.sim` holds the
single-rigid-body and PyBullet simulators; `srbmpc_ros.hardware` the CAN drive layer;
`srbmpc_ros.nodes` the thin rclpy adapters.
"""
__version__ = '0.1.0'
