<?xml version="1.0"?>
<!--
  UR5 (CB3) written from Universal Robots' published standard DH parameters.

  Link frames are DH frames: base_link is DH frame 0, tool0 is DH frame 6, and joint i
  rotates about the z axis of DH frame i-1, so that
      X_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
  with d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823], a = [0, -0.425, -0.39225, 0, 0, 0],
  alpha = [pi/2, 0, 0, pi/2, -pi/2, 0].  The body frame of the link moved by joint i is DH frame
  i-1 rotated by Rz(q_i); the constant part Tz(d_i) Tx(a_i) Rx(alpha_i) of link i is the origin of
  joint i+1 (of the fixed tool0 joint for i = 6).  Hence this URDF's base_link is the DH base frame,
  which is ur_description's "base" frame (ur_description's base_link is rotated by pi about z).

  Geometry (collision = visual, primitives only) follows the real link layout: the upper arm runs along
  x of upper_arm_link from joint 2 (x = 0) to joint 3 (x = a2) offset by the shoulder offset 0.13585 m
  along the joint axis (z); the forearm runs along x of forearm_link from joint 3 to joint 4 (x = a3) in
  the plane z = 0.13585 - 0.1197 = 0.01615 m (elbow offset); the wrist 1 housing is coaxial with joint 4
  up to the joint-5 axis at z = d4 = 0.01615 + 0.093 m.  Radii: 0.06 m shoulder and upper-arm housings,
  0.05 m upper-arm tube and elbow housing, 0.045 m forearm tube and wrists.  The forearm tube is kept at
  0.045 m so that the wrist-2 housing (z from d4 - 0.045 = 0.064 m) clears it (tube top 0.061 m) when
  wrist 1 folds the wrist back over the forearm, as on the real arm.  No collision filter beyond
  Drake's automatic parent/child filtering is needed.

  Inertial data: masses and centres of mass from Universal Robots' published UR5 dynamics parameters
  (given in DH frame i, transformed here into the link body frames); rotational inertias are
  solid-cylinder approximations of each link about its centre of mass.
-->
<robot name="ur5">
  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
  <material name="ur_blue"><color rgba="0.36 0.62 0.86 1"/></material>
  <material name="ur_dark"><color rgba="0.2 0.2 0.22 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.00776" ixy="0" ixz="0" iyy="0.00776" iyz="0" izz="0.01125"/>
    </inertial>
    <visual name="base_link_base">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.08"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="base_link_base">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.00193 0.06355" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.00777" ixy="0" ixz="0" iyy="0.00777" iyz="0" izz="0.00666"/>
    </inertial>
    <visual name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.0995" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.099"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.0375 0.089159" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.075"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="shoulder_link_joint1_housing">
      <origin xyz="0 0 0.0995" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.099"/></geometry>
    </collision>
    <collision name="shoulder_link_joint2_housing">
      <origin xyz="0 -0.0375 0.089159" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.075"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.11336" rpy="0 0 0"/>
      <mass value="8.393"/>
      <inertia ixx="0.01511" ixy="0" ixz="0" iyy="0.13389" iyz="0" izz="0.13389"/>
    </inertial>
    <visual name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.13585" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="upper_arm_link_tube">
      <origin xyz="-0.2125 0 0.13585" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.425"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <visual name="upper_arm_link_elbow_housing">
      <origin xyz="-0.425 0 0.13585" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="upper_arm_link_shoulder_housing">
      <origin xyz="0 0 0.13585" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <collision name="upper_arm_link_tube">
      <origin xyz="-0.2125 0 0.13585" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.425"/></geometry>
    </collision>
    <collision name="upper_arm_link_elbow_housing">
      <origin xyz="-0.425 0 0.13585" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.24225 0 0.0265" rpy="0 0 0"/>
      <mass value="2.33"/>
      <inertia ixx="0.00291" ixy="0" ixz="0" iyy="0.03133" iyz="0" izz="0.03133"/>
    </inertial>
    <visual name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.01615" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="forearm_link_tube">
      <origin xyz="-0.196125 0 0.01615" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.39225"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <visual name="forearm_link_wrist1_housing">
      <origin xyz="-0.39225 0 0.01615" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="forearm_link_elbow_housing">
      <origin xyz="0 0 0.01615" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.09"/></geometry>
    </collision>
    <collision name="forearm_link_tube">
      <origin xyz="-0.196125 0 0.01615" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.045" length="0.39225"/></geometry>
    </collision>
    <collision name="forearm_link_wrist1_housing">
      <origin xyz="-0.39225 0 0.01615" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.01634 0.10735" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.001633" ixy="0" ixz="0" iyy="0.001633" iyz="0" izz="0.001234"/>
    </inertial>
    <visual name="wrist_1_link_housing">
      <origin xyz="0 0 0.1045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.099"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_1_link_housing">
      <origin xyz="0 0 0.1045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.099"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.01634 0.09285" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.001633" ixy="0" ixz="0" iyy="0.001633" iyz="0" izz="0.001234"/>
    </inertial>
    <visual name="wrist_2_link_housing">
      <origin xyz="0 0 0.06985" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1397"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision name="wrist_2_link_housing">
      <origin xyz="0 0 0.06985" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1397"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.08114" rpy="0 0 0"/>
      <mass value="0.1879"/>
      <inertia ixx="0.0001343" ixy="0" ixz="0" iyy="0.0001343" iyz="0" izz="0.0001903"/>
    </inertial>
    <visual name="wrist_3_link_housing">
      <origin xyz="0 0 0.05865" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.0473"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual name="wrist_3_link_flange">
      <origin xyz="0 0 0.0773" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0315" length="0.01"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision name="wrist_3_link_housing">
      <origin xyz="0 0 0.05865" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.0473"/></geometry>
    </collision>
    <collision name="wrist_3_link_flange">
      <origin xyz="0 0 0.0773" rpy="0 0 0"/>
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
    <origin xyz="0 0 0.089159" rpy="1.5707963267948966 0 0"/>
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
    <origin xyz="-0.39225 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.10915" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="tool0"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0823" rpy="0 0 0"/>
  </joint>
</robot>
