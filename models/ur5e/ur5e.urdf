<?xml version="1.0"?>
<!--
  UR5E written by scripts/make_ur_models.py (do not edit: regenerate) from
  Universal Robots' published DH parameters d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996],
  a = [0, -0.425, -0.3922, 0, 0, 0], alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  (link frames are DH frames, as in models/ur5/ur5.urdf); joint limits +-2 pi (elbow +-pi); joint speeds
  [180, 180, 180, 180, 180, 180] deg/s; cylinder collision geometry with the upper arm 0.138 m and the forearm
  0.007000000000000006 m along the joint axes from the DH frames (radii: see the script).
-->
<robot name="ur5e">
  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
  <material name="ur_blue"><color rgba="0.36 0.62 0.86 1"/></material>
  <material name="ur_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.046250000000000006" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.008477083333333335" ixy="0" ixz="0" iyy="0.008477083333333335" iyz="0" izz="0.01125"/>
    </inertial>
    <visual name="base_link_base">
      <origin xyz="0 0 0.046250000000000006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.09250000000000001"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base_link_base">
      <origin xyz="0 0 0.046250000000000006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.09250000000000001"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0 0.1625" rpy="0 0 0"/>
      <mass value="3.761"/>
      <inertia ixx="0.011408366666666662" ixy="0" ixz="0" iyy="0.011408366666666662" iyz="0" izz="0.0067698"/>
    </inertial>
    <visual name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.14250000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15999999999999998"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.14250000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15999999999999998"/></geometry>
    </collision>
    <visual name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.03900000000000001 0.1625" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.07800000000000001"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.03900000000000001 0.1625" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.07800000000000001"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.138" rpy="0 0 0"/>
      <mass value="8.058"/>
      <inertia ixx="0.010072500000000002" ixy="0" ixz="0" iyy="0.12632593749999999" iyz="0" izz="0.12632593749999999"/>
    </inertial>
    <visual name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.138" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.138" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <visual name="upper_arm_link_tube">
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.425"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_link_tube">
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.425"/></geometry>
    </collision>
    <visual name="upper_arm_link_elbow_housing">
      <origin xyz="-0.425 0 0.138" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_elbow_housing">
      <origin xyz="-0.425 0 0.138" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.1961 0 0.007000000000000006" rpy="0 0 0"/>
      <mass value="2.846"/>
      <inertia ixx="0.002881575" ixy="0" ixz="0" iyy="0.03792196338666667" iyz="0" izz="0.03792196338666667"/>
    </inertial>
    <visual name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.007000000000000006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.007000000000000006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.09"/></geometry>
    </collision>
    <visual name="forearm_link_tube">
      <origin xyz="-0.1961 0 0.007000000000000006" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.3922"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_link_tube">
      <origin xyz="-0.1961 0 0.007000000000000006" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.3922"/></geometry>
    </collision>
    <visual name="forearm_link_wrist1_housing">
      <origin xyz="-0.3922 0 0.007000000000000006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_wrist1_housing">
      <origin xyz="-0.3922 0 0.007000000000000006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0 0.1333" rpy="0 0 0"/>
      <mass value="1.37"/>
      <inertia ixx="0.0018125100000000005" ixy="0" ixz="0" iyy="0.0018125100000000005" iyz="0" izz="0.0013871250000000001"/>
    </inertial>
    <visual name="wrist_1_link_housing">
      <origin xyz="0 0 0.1333" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.099"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_link_housing">
      <origin xyz="0 0 0.1333" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.099"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.0997" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.0029264180833333334" ixy="0" ixz="0" iyy="0.0029264180833333334" iyz="0" izz="0.00131625"/>
    </inertial>
    <visual name="wrist_2_link_housing">
      <origin xyz="0 0 0.07235" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1447"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_link_housing">
      <origin xyz="0 0 0.07235" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1447"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.07597499999999999" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.000252688359375" ixy="0" ixz="0" iyy="0.000252688359375" iyz="0" izz="0.0003695625"/>
    </inertial>
    <visual name="wrist_3_link_housing">
      <origin xyz="0 0 0.065975" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04725"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_3_link_housing">
      <origin xyz="0 0 0.065975" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04725"/></geometry>
    </collision>
    <visual name="wrist_3_link_flange">
      <origin xyz="0 0 0.09459999999999999" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.01"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="wrist_3_link_flange">
      <origin xyz="0 0 0.09459999999999999" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="tool0"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
  </joint>
</robot>
