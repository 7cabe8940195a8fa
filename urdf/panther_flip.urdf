<?xml version="1.0"?>
<!--
  panther_flip: panther.urdf with stronger actuators and wider joint ranges, for the back flip
  in PyBullet only (config/robots/panther_flip.yaml says why). Differences from panther.urdf,
  nothing else: every joint's effort 8 -> 35 N m; ab/ad range +-0.7 -> +-1.8 rad; hip pitch
  upper limit 2.4 -> 2.8 rad. Generated from panther.urdf by replacing the <limit> tags.
-->
<!--
  panther: the quadruped of Ding, Pandala & Park, ICRA 2019 (Table I), as a URDF.
  Table I: total mass 5.5 kg, body inertia diag(0.026, 0.112, 0.075) kg m^2, body 0.3 x 0.2 m,
  3-DoF legs (hip ab/ad, hip pitch, knee), thigh and shank 0.14 m, legs under 10 % of the mass,
  hips at (+-0.1505, +-0.094, 0) m from the CoM.
  Values the paper does not give (see docs/robot_models.md and config/robots/panther.yaml):
  - leg masses per leg: hip 0.03, thigh 0.06, shank 0.02, foot 0.01 kg (0.12 kg a leg, legs
    8.7 % of the total: the actuators sit in the body, as on quasi-direct-drive robots with
    light legs);
  - each joint's actuator adds 5e-4 kg m^2 of reflected rotor inertia (armature) about its
    axis, lumped into the link that joint moves as a thin disc (5e-4 about the axis, 2.5e-4
    about the other two: PyBullet has no armature and rejects inertias that break the
    triangle inequality); links are otherwise rods (thigh r 0.01 m, shank r 0.006 m);
  - foot: sphere of radius 0.015 m centred at the shank end (the kinematic foot point);
  - Table I's inertia breaks the triangle inequality (I_yy 0.112 > I_xx + I_zz 0.101), so no
    mass distribution has it. The body link's inertial (mass 5.02 kg, CoM offset, full
    tensor) makes the whole robot at the nominal stance (nominal_joint_angles_rad) have its
    CoM at the body frame origin and the nearest realizable inertia, equal relative error
    on each axis: diag(0.02865, 0.10057, 0.08265) kg m^2 (+10.2 %, -10.2 %, +10.2 %);
  - collision shapes: the body box (0.3 x 0.2 x 0.06 m) and the four foot spheres only.
  Frames: body x forward, y left, z up; at zero joint angles the legs hang straight down;
  joint axes +x (ab/ad), +y (pitch, knee), so positive pitch swings the foot backward.
  Load in PyBullet with flags=URDF_USE_INERTIA_FROM_FILE.
-->
<robot name="panther">
  <material name="body_grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="leg_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="foot_black"><color rgba="0.05 0.05 0.05 1"/></material>

  <link name="body">
    <inertial>
      <origin xyz="0.0033494 0 0.0058964" rpy="0 0 0"/>
      <mass value="5.02"/>
      <inertia ixx="0.0165327" ixy="0" ixz="0.0013994" iyy="0.0796103" iyz="0" izz="0.0632776"/>
    </inertial>
    <visual>
      <geometry><box size="0.3 0.2 0.06"/></geometry>
      <material name="body_grey"/>
    </visual>
    <collision>
      <geometry><box size="0.3 0.2 0.06"/></geometry>
    </collision>
  </link>

  <!-- FL leg -->
  <joint name="FL_hip_abad" type="revolute">
    <parent link="body"/>
    <child link="FL_hip"/>
    <origin xyz="0.1505 0.094 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="FL_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="0.00051" ixy="0" ixz="0" iyy="0.00026" iyz="0" izz="0.00026"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <origin xyz="0 0 0" rpy="0 1.5708 0"/>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="FL_hip_pitch" type="revolute">
    <parent link="FL_hip"/>
    <child link="FL_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="2.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="FL_thigh">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.0003495" ixy="0" ixz="0" iyy="0.0005995" iyz="0" izz="0.000253"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="FL_knee" type="revolute">
    <parent link="FL_thigh"/>
    <child link="FL_shank"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.7" upper="-0.2" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="FL_shank">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00028285" ixy="0" ixz="0" iyy="0.00053285" iyz="0" izz="0.00025036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.012 0.012 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="FL_foot_fixed" type="fixed">
    <parent link="FL_shank"/>
    <child link="FL_foot"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
  </joint>
  <link name="FL_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.000001" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.015"/></geometry>
    </collision>
  </link>

  <!-- FR leg -->
  <joint name="FR_hip_abad" type="revolute">
    <parent link="body"/>
    <child link="FR_hip"/>
    <origin xyz="0.1505 -0.094 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="FR_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="0.00051" ixy="0" ixz="0" iyy="0.00026" iyz="0" izz="0.00026"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <origin xyz="0 0 0" rpy="0 1.5708 0"/>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="FR_hip_pitch" type="revolute">
    <parent link="FR_hip"/>
    <child link="FR_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="2.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="FR_thigh">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.0003495" ixy="0" ixz="0" iyy="0.0005995" iyz="0" izz="0.000253"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="FR_knee" type="revolute">
    <parent link="FR_thigh"/>
    <child link="FR_shank"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.7" upper="-0.2" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="FR_shank">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00028285" ixy="0" ixz="0" iyy="0.00053285" iyz="0" izz="0.00025036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.012 0.012 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="FR_foot_fixed" type="fixed">
    <parent link="FR_shank"/>
    <child link="FR_foot"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
  </joint>
  <link name="FR_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.000001" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.015"/></geometry>
    </collision>
  </link>

  <!-- HL leg -->
  <joint name="HL_hip_abad" type="revolute">
    <parent link="body"/>
    <child link="HL_hip"/>
    <origin xyz="-0.1505 0.094 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="HL_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="0.00051" ixy="0" ixz="0" iyy="0.00026" iyz="0" izz="0.00026"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <origin xyz="0 0 0" rpy="0 1.5708 0"/>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="HL_hip_pitch" type="revolute">
    <parent link="HL_hip"/>
    <child link="HL_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="2.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="HL_thigh">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.0003495" ixy="0" ixz="0" iyy="0.0005995" iyz="0" izz="0.000253"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="HL_knee" type="revolute">
    <parent link="HL_thigh"/>
    <child link="HL_shank"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.7" upper="-0.2" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="HL_shank">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00028285" ixy="0" ixz="0" iyy="0.00053285" iyz="0" izz="0.00025036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.012 0.012 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="HL_foot_fixed" type="fixed">
    <parent link="HL_shank"/>
    <child link="HL_foot"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
  </joint>
  <link name="HL_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.000001" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.015"/></geometry>
    </collision>
  </link>

  <!-- HR leg -->
  <joint name="HR_hip_abad" type="revolute">
    <parent link="body"/>
    <child link="HR_hip"/>
    <origin xyz="-0.1505 -0.094 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="HR_hip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="0.00051" ixy="0" ixz="0" iyy="0.00026" iyz="0" izz="0.00026"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.025" length="0.03"/></geometry>
      <origin xyz="0 0 0" rpy="0 1.5708 0"/>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="HR_hip_pitch" type="revolute">
    <parent link="HR_hip"/>
    <child link="HR_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="2.8" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="HR_thigh">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.0003495" ixy="0" ixz="0" iyy="0.0005995" iyz="0" izz="0.000253"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="HR_knee" type="revolute">
    <parent link="HR_thigh"/>
    <child link="HR_shank"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.7" upper="-0.2" effort="35.0" velocity="30.0"/>
  </joint>
  <link name="HR_shank">
    <inertial>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="0.00028285" ixy="0" ixz="0" iyy="0.00053285" iyz="0" izz="0.00025036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><box size="0.012 0.012 0.14"/></geometry>
      <material name="leg_dark"/>
    </visual>
  </link>
  <joint name="HR_foot_fixed" type="fixed">
    <parent link="HR_shank"/>
    <child link="HR_foot"/>
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
  </joint>
  <link name="HR_foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.000001" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.015"/></geometry>
    </collision>
  </link>
</robot>
