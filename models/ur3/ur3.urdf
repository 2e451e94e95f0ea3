<?xml version="1.0"?>
<!--
  UR3 written by scripts/make_ur_models.py (do not edit: regenerate) from
  Universal Robots' published DH parameters d = [0.1519, 0, 0, 0.11235, 0.08535, 0.0819],
  a = [0, -0.24365, -0.21325, 0, 0, 0], alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  (link frames are DH frames, as in models/ur5/ur5.urdf); joint limits +-2 pi (elbow +-pi); joint speeds
  [180, 180, 180, 360, 360, 360] deg/s; cylinder collision geometry with the upper arm 0.1198 m and the forearm
  0.027300000000000005 m along the joint axes from the DH frames (radii: see the script).
-->
<robot name="ur3">
  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
  <material name="ur_blue"><color rgba="0.36 0.62 0.86 1"/></material>
  <material name="ur_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.04845000000000001" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0036129350000000007" ixy="0" ixz="0" iyy="0.0036129350000000007" iyz="0" izz="0.004096"/>
    </inertial>
    <visual name="base_link_base">
      <origin xyz="0 0 0.04845000000000001" rpy="0 0 0"/>
      <geometry><cylinder radius="0.064" length="0.09690000000000001"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base_link_base">
      <origin xyz="0 0 0.04845000000000001" rpy="0 0 0"/>
      <geometry><cylinder radius="0.064" length="0.09690000000000001"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0 0.1519" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.003829166666666667" ixy="0" ixz="0" iyy="0.003829166666666667" iyz="0" izz="0.002025"/>
    </inertial>
    <visual name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.13190000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.13190000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.13"/></geometry>
    </collision>
    <visual name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.0374 0.1519" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.0748"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.0374 0.1519" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.0748"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.121825 0 0.1198" rpy="0 0 0"/>
      <mass value="3.42"/>
      <inertia ixx="0.0020947500000000003" ixy="0" ixz="0" iyy="0.017966491912500004" iyz="0" izz="0.017966491912500004"/>
    </inertial>
    <visual name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.1198" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.1198" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
    </collision>
    <visual name="upper_arm_link_tube">
      <origin xyz="-0.121825 0 0.1198" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.24365"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_link_tube">
      <origin xyz="-0.121825 0 0.1198" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.24365"/></geometry>
    </collision>
    <visual name="upper_arm_link_elbow_housing">
      <origin xyz="-0.24365 0 0.1198" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_elbow_housing">
      <origin xyz="-0.24365 0 0.1198" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.106625 0 0.027300000000000005" rpy="0 0 0"/>
      <mass value="1.26"/>
      <inertia ixx="0.00064512" ixy="0" ixz="0" iyy="0.005097494062499999" iyz="0" izz="0.005097494062499999"/>
    </inertial>
    <visual name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.027300000000000005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.064"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.027300000000000005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.064"/></geometry>
    </collision>
    <visual name="forearm_link_tube">
      <origin xyz="-0.106625 0 0.027300000000000005" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.032" length="0.21325"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_link_tube">
      <origin xyz="-0.106625 0 0.027300000000000005" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.032" length="0.21325"/></geometry>
    </collision>
    <visual name="forearm_link_wrist1_housing">
      <origin xyz="-0.21325 0 0.027300000000000005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.064"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_wrist1_housing">
      <origin xyz="-0.21325 0 0.027300000000000005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.064"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0 0.11235" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0005352106666666667" ixy="0" ixz="0" iyy="0.0005352106666666667" iyz="0" izz="0.0004096"/>
    </inertial>
    <visual name="wrist_1_link_housing">
      <origin xyz="0 0 0.11235" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.0704"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_link_housing">
      <origin xyz="0 0 0.11235" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.0704"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.08535" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0011228681666666668" ixy="0" ixz="0" iyy="0.0011228681666666668" iyz="0" izz="0.0004096"/>
    </inertial>
    <visual name="wrist_2_link_housing">
      <origin xyz="0 0 0.058675" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.11735"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_link_housing">
      <origin xyz="0 0 0.058675" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.11735"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.06509999999999999" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.000122528" ixy="0" ixz="0" iyy="0.000122528" iyz="0" izz="0.0001792"/>
    </inertial>
    <visual name="wrist_3_link_housing">
      <origin xyz="0 0 0.0551" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.033600000000000005"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_3_link_housing">
      <origin xyz="0 0 0.0551" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.033600000000000005"/></geometry>
    </collision>
    <visual name="wrist_3_link_flange">
      <origin xyz="0 0 0.0769" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0224" length="0.01"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="wrist_3_link_flange">
      <origin xyz="0 0 0.0769" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0224" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.1519" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.24365 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.21325 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="12" velocity="6.283185307179586"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.11235" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="12" velocity="6.283185307179586"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.08535" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="12" velocity="6.283185307179586"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="tool0"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0819" rpy="0 0 0"/>
  </joint>
</robot>
