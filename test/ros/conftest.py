"""The node tests' harness fixture (ros_harness.Harness: own context, bounded spins)."""
import pytest


@pytest.fixture
def harness():
    pytest.importorskip('rclpy')
    from ros_harness import Harness
    h = Harness()
    yield h
    h.close()
