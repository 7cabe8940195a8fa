"""The fall (tools/run_data.fallen, through stack_demo.summary): height above the ground under
the body and tilt from the ground's normal, on the sim's slope (Record.slope_rad), not world
z and world tilt."""
import numpy as np
import pytest

pytest.importorskip('rclpy')

from scipy.spatial.transform import Rotation  # noqa: E402

from srbmpc_ros.tools.run_data import (FALL_HEIGHT_FRACTION, FALL_TILT_DEG,  # noqa: E402
                                      ground_relative)
from srbmpc_ros.tools.stack_demo import Record, body_z_of, rpy_of, summary  # noqa: E402

NOMINAL_M = 0.2


def _walk(slope_rad, above_m=NOMINAL_M, extra_pitch_rad=0.0, distance_m=2.0, yaw_rad=0.0):
    """A record walking `distance_m` along +x on the plane z = tan(slope) x at above_m over
    it, the body along the slope (pitch -slope) plus extra_pitch_rad, heading yaw_rad."""
    t = np.linspace(0.0, 5.0, 251)
    x = np.linspace(0.0, distance_m, t.size)
    p = np.column_stack([x, np.zeros_like(x), np.tan(slope_rad) * x + above_m])
    R = Rotation.from_euler('ZYX', [yaw_rad, -slope_rad + extra_pitch_rad, 0.0]).as_matrix()
    rpy = np.tile(rpy_of(R), (t.size, 1))
    v = np.gradient(p, t, axis=0)
    return Record(t_s=t, p=p, v_world=v, rpy=rpy, est_p=p.copy(), est_v=v.copy(), wall_s=5.0,
                  counters={}, slope_rad=slope_rad)


def test_walking_down_a_slope_is_no_fall_but_a_collapse_or_a_tip_over_on_it_is():
    down = _walk(np.radians(-10.0))
    assert down.p[:, 2].min() < FALL_HEIGHT_FRACTION * NOMINAL_M   # world z: the old flag
    s = summary(down, NOMINAL_M)
    assert not s['fell'], s
    assert s['height_above_ground_min_m'] == pytest.approx(NOMINAL_M)
    assert s['max_tilt_to_ground_deg'] == pytest.approx(0.0, abs=1e-6)
    # along a 48 deg slope the body is 48 deg off the world vertical
    steep = summary(_walk(np.radians(48.0), yaw_rad=0.7), NOMINAL_M)
    assert not steep['fell'] and steep['max_roll_pitch_deg'] > FALL_TILT_DEG, steep
    collapsed = summary(_walk(np.radians(-10.0), above_m=0.45 * NOMINAL_M), NOMINAL_M)
    assert collapsed['fell'] and collapsed['height_above_ground_min_m'] == \
        pytest.approx(0.45 * NOMINAL_M)
    low = summary(_walk(np.radians(-10.0), above_m=0.55 * NOMINAL_M), NOMINAL_M)
    assert not low['fell'], low
    tipped = summary(_walk(np.radians(-10.0), extra_pitch_rad=np.radians(50.0)), NOMINAL_M)
    assert tipped['fell'] and tipped['max_tilt_to_ground_deg'] == pytest.approx(50.0)
    leaning = summary(_walk(np.radians(-10.0), extra_pitch_rad=np.radians(40.0)), NOMINAL_M)
    assert not leaning['fell'], leaning
    # on flat ground the ground's normal is the world vertical
    flat = summary(_walk(0.0, extra_pitch_rad=np.radians(50.0)), NOMINAL_M)
    assert flat['fell'] and flat['max_tilt_to_ground_deg'] == pytest.approx(50.0)


def test_the_tilt_from_the_normal_is_the_angle_of_the_body_z_axis():
    """Against the body z axis of the rotation itself, for random attitudes and slopes."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        slope = rng.uniform(-0.4, 0.4)
        R = Rotation.from_rotvec(rng.normal(0.0, 0.5, 3)).as_matrix()
        p = rng.normal(0.0, 1.0, (1, 3))
        height, tilt = ground_relative(p, body_z_of(rpy_of(R)[None]), slope)
        normal = np.array([-np.sin(slope), 0.0, np.cos(slope)])
        assert tilt[0] == pytest.approx(np.degrees(np.arccos(R[:, 2] @ normal)), abs=1e-9)
        assert height[0] == pytest.approx(p[0, 2] - np.tan(slope) * p[0, 0])
