<?xml version="1.0"?>
<!--
  UR20 written by scripts/make_ur_models.py (do not edit: regenerate) from
  Universal Robots' published DH parameters d = [0.2363, 0, 0, 0.201, 0.1593, 0.1543],
  a = [0, -0.862, -0.7287, 0, 0, 0], alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  (link frames are DH frames, as in models/ur5/ur5.urdf); joint limits +-2 pi (elbow +-pi); joint speeds
  [120, 120, 150, 210, 210, 210] deg/s; cylinder collision geometry with the upper arm 0.26 m and the forearm
  0.0466 m along the joint axes from the DH frames (radii: see the script).
-->
<robot name="ur20">
  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
  <material name="ur_blue"><color rgba="0.36 0.62 0.86 1"/></material>
  <material name="ur_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.06315" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.040646959999999996" ixy="0" ixz="0" iyy="0.040646959999999996" iyz="0" izz="0.060024999999999995"/>
    </inertial>
    <visual name="base_link_base">
      <origin xyz="0 0 0.06315" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1225" length="0.1263"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base_link_base">
      <origin xyz="0 0 0.06315" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1225" length="0.1263"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0 0.2363" rpy="0 0 0"/>
      <mass value="16.343"/>
      <inertia ixx="0.11930390000000003" ixy="0" ixz="0" iyy="0.11930390000000003" iyz="0" izz="0.08171500000000001"/>
    </inertial>
    <visual name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.21630000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.24000000000000005"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.21630000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.24000000000000005"/></geometry>
    </collision>
    <visual name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.08 0.2363" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.16"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.08 0.2363" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.431 0 0.26" rpy="0 0 0"/>
      <mass value="29.632"/>
      <inertia ixx="0.09482240000000002" ixy="0" ixz="0" iyy="1.8822345173333332" iyz="0" izz="1.8822345173333332"/>
    </inertial>
    <visual name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.26" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.26" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
    </collision>
    <visual name="upper_arm_link_tube">
      <origin xyz="-0.431 0 0.26" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.08" length="0.862"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_link_tube">
      <origin xyz="-0.431 0 0.26" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.08" length="0.862"/></geometry>
    </collision>
    <visual name="upper_arm_link_elbow_housing">
      <origin xyz="-0.862 0 0.26" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_elbow_housing">
      <origin xyz="-0.862 0 0.26" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.36435 0 0.0466" rpy="0 0 0"/>
      <mass value="7.879"/>
      <inertia ixx="0.014182199999999999" ixy="0" ixz="0" iyy="0.3557392727925" iyz="0" izz="0.3557392727925"/>
    </inertial>
    <visual name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.0466" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.0466" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.12"/></geometry>
    </collision>
    <visual name="forearm_link_tube">
      <origin xyz="-0.36435 0 0.0466" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.06" length="0.7287"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_link_tube">
      <origin xyz="-0.36435 0 0.0466" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.06" length="0.7287"/></geometry>
    </collision>
    <visual name="forearm_link_wrist1_housing">
      <origin xyz="-0.7287 0 0.0466" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_wrist1_housing">
      <origin xyz="-0.7287 0 0.0466" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0 0.201" rpy="0 0 0"/>
      <mass value="3.054"/>
      <inertia ixx="0.007183008" ixy="0" ixz="0" iyy="0.007183008" iyz="0" izz="0.0054972"/>
    </inertial>
    <visual name="wrist_1_link_housing">
      <origin xyz="0 0 0.201" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.132"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_link_housing">
      <origin xyz="0 0 0.201" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.132"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.1593" rpy="0 0 0"/>
      <mass value="3.126"/>
      <inertia ixx="0.015341493644999997" ixy="0" ixz="0" iyy="0.015341493644999997" iyz="0" izz="0.0056267999999999995"/>
    </inertial>
    <visual name="wrist_2_link_housing">
      <origin xyz="0 0 0.10965" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2193"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_link_housing">
      <origin xyz="0 0 0.10965" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2193"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.12279999999999999" rpy="0 0 0"/>
      <mass value="0.846"/>
      <inertia ixx="0.0010412145" ixy="0" ixz="0" iyy="0.0010412145" iyz="0" izz="0.0015228"/>
    </inertial>
    <visual name="wrist_3_link_housing">
      <origin xyz="0 0 0.11279999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.063"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_3_link_housing">
      <origin xyz="0 0 0.11279999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.063"/></geometry>
    </collision>
    <visual name="wrist_3_link_flange">
      <origin xyz="0 0 0.1493" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041999999999999996" length="0.01"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="wrist_3_link_flange">
      <origin xyz="0 0 0.1493" rpy="0 0 0"/>
      <geometry><cylinder radius="0.041999999999999996" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="738" velocity="2.0943951023931953"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.2363" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="738" velocity="2.0943951023931953"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.862 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="433" velocity="2.6179938779914944"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.7287 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.6651914291880923"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.201" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.6651914291880923"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.1593" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.6651914291880923"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="tool0"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.1543" rpy="0 0 0"/>
  </joint>
</robot>
