"""Live-tunable parameters take effect in the running node; read-only ones are refused."""
import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.parameter import Parameter  # noqa: E402

from srbmpc_ros.nodes.sim_node import SimNode  # noqa: E402

pytestmark = pytest.mark.ros


def test_a_live_parameter_reaches_the_node_and_a_read_only_one_is_refused():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = SimNode(context=context)
        try:
            assert node.params['stop_after_s'] == 0.0
            result = node.set_parameters([Parameter('stop_after_s', Parameter.Type.DOUBLE,
                                                    1.5)])[0]
            assert result.successful
            assert node.params['stop_after_s'] == 1.5          # what the node acts on
            refused = node.set_parameters([Parameter('physics_dt_s', Parameter.Type.DOUBLE,
                                                     0.002)])[0]
            assert not refused.successful
            assert node.params['physics_dt_s'] == 0.001
            out_of_range = node.set_parameters([Parameter('push_duration_s',
                                                          Parameter.Type.DOUBLE, -1.0)])[0]
            assert not out_of_range.successful
            assert node.params['push_duration_s'] == 0.1
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_estimator_noise_is_live_and_zero_means_the_robot_description():
    from srbmpc_ros.nodes.state_estimator_node import StateEstimatorNode
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = StateEstimatorNode(context=context)
        try:
            settings = node.fusion.estimator.settings
            robot_value = settings.foot_velocity_std_mps          # panther.yaml: 0.05
            assert robot_value == 0.05
            assert node.set_parameters([Parameter('foot_velocity_std_mps',
                                                  Parameter.Type.DOUBLE, 0.2)])[0].successful
            assert node.fusion.estimator.settings.foot_velocity_std_mps == 0.2
            assert node.fusion.estimator.settings.process_accel_density == \
                settings.process_accel_density                     # the others unchanged
            refused = node.set_parameters([Parameter('foot_velocity_std_mps',
                                                     Parameter.Type.DOUBLE, -1.0)])[0]
            assert not refused.successful and refused.reason
            assert node.fusion.estimator.settings.foot_velocity_std_mps == 0.2
            assert node.set_parameters([Parameter('foot_velocity_std_mps',
                                                  Parameter.Type.DOUBLE, 0.0)])[0].successful
            assert node.fusion.estimator.settings.foot_velocity_std_mps == robot_value
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
