<?xml version="1.0"?>
<!--
  UR10E written by scripts/make_ur_models.py (do not edit: regenerate) from
  Universal Robots' published DH parameters d = [0.1807, 0, 0, 0.17415, 0.11985, 0.11655],
  a = [0, -0.6127, -0.57155, 0, 0, 0], alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  (link frames are DH frames, as in models/ur5/ur5.urdf); joint limits +-2 pi (elbow +-pi); joint speeds
  [120, 120, 180, 180, 180, 180] deg/s; cylinder collision geometry with the upper arm 0.176 m and the forearm
  0.03899999999999998 m along the joint axes from the DH frames (radii: see the script).
-->
<robot name="ur10e">
  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
  <material name="ur_blue"><color rgba="0.36 0.62 0.86 1"/></material>
  <material name="ur_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.047850000000000004" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.012077830000000003" ixy="0" ixz="0" iyy="0.012077830000000003" iyz="0" izz="0.01805"/>
    </inertial>
    <visual name="base_link_base">
      <origin xyz="0 0 0.047850000000000004" rpy="0 0 0"/>
      <geometry><cylinder radius="0.095" length="0.09570000000000001"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base_link_base">
      <origin xyz="0 0 0.047850000000000004" rpy="0 0 0"/>
      <geometry><cylinder radius="0.095" length="0.09570000000000001"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0 0.1807" rpy="0 0 0"/>
      <mass value="7.369"/>
      <inertia ixx="0.03253106458333333" ixy="0" ixz="0" iyy="0.03253106458333333" iyz="0" izz="0.0207253125"/>
    </inertial>
    <visual name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.1607" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.18999999999999997"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.1607" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.18999999999999997"/></geometry>
    </collision>
    <visual name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.050499999999999996 0.1807" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.10099999999999999"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.050499999999999996 0.1807" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.075" length="0.10099999999999999"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.30635 0 0.176" rpy="0 0 0"/>
      <mass value="13.051"/>
      <inertia ixx="0.0197396375" ixy="0" ixz="0" iyy="0.4181500050658334" iyz="0" izz="0.4181500050658334"/>
    </inertial>
    <visual name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.176" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.15"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.176" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.15"/></geometry>
    </collision>
    <visual name="upper_arm_link_tube">
      <origin xyz="-0.30635 0 0.176" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.055" length="0.6127"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="upper_arm_link_tube">
      <origin xyz="-0.30635 0 0.176" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.055" length="0.6127"/></geometry>
    </collision>
    <visual name="upper_arm_link_elbow_housing">
      <origin xyz="-0.6127 0 0.176" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.15"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_elbow_housing">
      <origin xyz="-0.6127 0 0.176" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.285775 0 0.03899999999999998" rpy="0 0 0"/>
      <mass value="3.989"/>
      <inertia ixx="0.0040388625" ixy="0" ixz="0" iyy="0.11060978513104165" iyz="0" izz="0.11060978513104165"/>
    </inertial>
    <visual name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.03899999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.03899999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.09"/></geometry>
    </collision>
    <visual name="forearm_link_tube">
      <origin xyz="-0.285775 0 0.03899999999999998" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.57155"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision name="forearm_link_tube">
      <origin xyz="-0.285775 0 0.03899999999999998" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.57155"/></geometry>
    </collision>
    <visual name="forearm_link_wrist1_housing">
      <origin xyz="-0.57155 0 0.03899999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_wrist1_housing">
      <origin xyz="-0.57155 0 0.03899999999999998" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0 0.17415" rpy="0 0 0"/>
      <mass value="2.1"/>
      <inertia ixx="0.0027783000000000005" ixy="0" ixz="0" iyy="0.0027783000000000005" iyz="0" izz="0.00212625"/>
    </inertial>
    <visual name="wrist_1_link_housing">
      <origin xyz="0 0 0.17415" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.099"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_link_housing">
      <origin xyz="0 0 0.17415" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.099"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.11985" rpy="0 0 0"/>
      <mass value="1.98"/>
      <inertia ixx="0.005486336212499999" ixy="0" ixz="0" iyy="0.005486336212499999" iyz="0" izz="0.00200475"/>
    </inertial>
    <visual name="wrist_2_link_housing">
      <origin xyz="0 0 0.082425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.16485"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_link_housing">
      <origin xyz="0 0 0.082425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.16485"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.09292500000000001" rpy="0 0 0"/>
      <mass value="0.615"/>
      <inertia ixx="0.000425762578125" ixy="0" ixz="0" iyy="0.000425762578125" iyz="0" izz="0.0006226875"/>
    </inertial>
    <visual name="wrist_3_link_housing">
      <origin xyz="0 0 0.082925" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04725"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_3_link_housing">
      <origin xyz="0 0 0.082925" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04725"/></geometry>
    </collision>
    <visual name="wrist_3_link_flange">
      <origin xyz="0 0 0.11155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.01"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="wrist_3_link_flange">
      <origin xyz="0 0 0.11155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0943951023931953"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.1807" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0943951023931953"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.6127 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.57155 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.17415" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.11985" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="tool0"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.11655" rpy="0 0 0"/>
  </joint>
</robot>
