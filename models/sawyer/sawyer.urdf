<?xml version="1.0"?>
<!--
  Rethink Robotics Sawyer (7 DOF), the demonstration system, written from the joint origins, axes and
  limits published in sawyer_description (origins xyz in m / rpy in rad of each joint in its parent link,
  every joint about its own z axis; position limits in rad, velocity limits in rad/s; link masses as
  published).  Geometry (collision = visual) is primitive: each link is a capsule from its joint to the
  next joint plus a cylinder housing coaxial with the next joint; rotational inertias are cylinder
  approximations about each segment's midpoint.  The tool flange frame is `right_hand`.
-->
<robot name="sawyer">
  <material name="sawyer_red"><color rgba="0.78 0.12 0.12 1"/></material>
  <material name="sawyer_grey"><color rgba="0.3 0.3 0.32 1"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="2.0687"/>
      <inertia ixx="0.00529242" ixy="0" ixz="0" iyy="0.00529242" iyz="0" izz="0.00837824"/>
    </inertial>
    <visual name="base_pedestal">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.08"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="base_pedestal">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="right_l0">
    <inertial>
      <origin xyz="0.0405 0.025 0.1185" rpy="0 0 0"/>
      <mass value="5.3213"/>
      <inertia ixx="0.0364088" ixy="0" ixz="0" iyy="0.0364088" iyz="0" izz="0.0149662"/>
    </inertial>
    <visual name="right_l0_segment">
      <origin xyz="0.0405 0.025 0.1185" rpy="-0.19704266243516558 0.3293261670478376 0"/>
      <geometry><capsule radius="0.075" length="0.25540164447395397"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual name="right_l0_next_joint_housing">
      <origin xyz="0.081 0.05 0.237" rpy="-1.5707963267948966 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.07500000000000001" length="0.15"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l0_segment">
      <origin xyz="0.0405 0.025 0.1185" rpy="-0.19704266243516558 0.3293261670478376 0"/>
      <geometry><capsule radius="0.075" length="0.25540164447395397"/></geometry>
    </collision>
    <collision name="right_l0_next_joint_housing">
      <origin xyz="0.081 0.05 0.237" rpy="-1.5707963267948966 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.07500000000000001" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="right_l1">
    <inertial>
      <origin xyz="0 -0.07 0.07125" rpy="0 0 0"/>
      <mass value="4.505"/>
      <inertia ixx="0.0205001" ixy="0" ixz="0" iyy="0.0205001" iyz="0" izz="0.0110373"/>
    </inertial>
    <visual name="right_l1_segment">
      <origin xyz="0 -0.07 0.07125" rpy="0.7765488368811907 0 0"/>
      <geometry><capsule radius="0.07" length="0.19976548750972975"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual name="right_l1_next_joint_housing">
      <origin xyz="0 -0.14 0.1425" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.14"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l1_segment">
      <origin xyz="0 -0.07 0.07125" rpy="0.7765488368811907 0 0"/>
      <geometry><capsule radius="0.07" length="0.19976548750972975"/></geometry>
    </collision>
    <collision name="right_l1_next_joint_housing">
      <origin xyz="0 -0.14 0.1425" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="right_l2">
    <inertial>
      <origin xyz="0 -0.021 0.13" rpy="0 0 0"/>
      <mass value="1.745"/>
      <inertia ixx="0.0116572" ixy="0" ixz="0" iyy="0.0116572" iyz="0" izz="0.003141"/>
    </inertial>
    <visual name="right_l2_segment">
      <origin xyz="0 -0.021 0.13" rpy="0.16015496112206565 0 0"/>
      <geometry><capsule radius="0.06" length="0.2633704615176121"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual name="right_l2_next_joint_housing">
      <origin xyz="0 -0.042 0.26" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.12"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l2_segment">
      <origin xyz="0 -0.021 0.13" rpy="0.16015496112206565 0 0"/>
      <geometry><capsule radius="0.06" length="0.2633704615176121"/></geometry>
    </collision>
    <collision name="right_l2_next_joint_housing">
      <origin xyz="0 -0.042 0.26" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="right_l3">
    <inertial>
      <origin xyz="0 -0.0625 -0.06325" rpy="0 0 0"/>
      <mass value="2.5097"/>
      <inertia ixx="0.00887331" ixy="0" ixz="0" iyy="0.00887331" iyz="0" izz="0.00451746"/>
    </inertial>
    <visual name="right_l3_segment">
      <origin xyz="0 -0.0625 -0.06325" rpy="0.7794340194036072 3.141592653589793 0"/>
      <geometry><capsule radius="0.06" length="0.1778405184427891"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual name="right_l3_next_joint_housing">
      <origin xyz="0 -0.125 -0.1265" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l3_segment">
      <origin xyz="0 -0.0625 -0.06325" rpy="0.7794340194036072 3.141592653589793 0"/>
      <geometry><capsule radius="0.06" length="0.1778405184427891"/></geometry>
    </collision>
    <collision name="right_l3_next_joint_housing">
      <origin xyz="0 -0.125 -0.1265" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="right_l4">
    <inertial>
      <origin xyz="0 0.0155 0.1375" rpy="0 0 0"/>
      <mass value="1.1136"/>
      <inertia ixx="0.00780318" ixy="0" ixz="0" iyy="0.00780318" iyz="0" izz="0.001392"/>
    </inertial>
    <visual name="right_l4_segment">
      <origin xyz="0 0.0155 0.1375" rpy="-0.11225338901228234 0 0"/>
      <geometry><capsule radius="0.05" length="0.27674175687814084"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual name="right_l4_next_joint_housing">
      <origin xyz="0 0.031 0.275" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.1"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l4_segment">
      <origin xyz="0 0.0155 0.1375" rpy="-0.11225338901228234 0 0"/>
      <geometry><capsule radius="0.05" length="0.27674175687814084"/></geometry>
    </collision>
    <collision name="right_l4_next_joint_housing">
      <origin xyz="0 0.031 0.275" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="right_l5">
    <inertial>
      <origin xyz="0 -0.055 0.05265" rpy="0 0 0"/>
      <mass value="1.5625"/>
      <inertia ixx="0.00399585" ixy="0" ixz="0" iyy="0.00399585" iyz="0" izz="0.00195312"/>
    </inertial>
    <visual name="right_l5_segment">
      <origin xyz="0 -0.055 0.05265" rpy="0.8072247013435985 0 0"/>
      <geometry><capsule radius="0.05" length="0.15227636060794203"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual name="right_l5_next_joint_housing">
      <origin xyz="0 -0.11 0.1053" rpy="-1.5707963267948966 -0.17453 3.141592653589793"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l5_segment">
      <origin xyz="0 -0.055 0.05265" rpy="0.8072247013435985 0 0"/>
      <geometry><capsule radius="0.05" length="0.15227636060794203"/></geometry>
    </collision>
    <collision name="right_l5_next_joint_housing">
      <origin xyz="0 -0.11 0.1053" rpy="-1.5707963267948966 -0.17453 3.141592653589793"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="right_l6">
    <inertial>
      <origin xyz="0 0 0.01225" rpy="0 0 0"/>
      <mass value="0.3292"/>
      <inertia ixx="0.000200263" ixy="0" ixz="0" iyy="0.000200263" iyz="0" izz="0.00026336"/>
    </inertial>
    <visual name="right_l6_flange">
      <origin xyz="0 0 0.01225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0245"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l6_flange">
      <origin xyz="0 0 0.01225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0245"/></geometry>
    </collision>
  </link>
  <joint name="right_j0" type="revolute">
    <parent link="base"/>
    <child link="right_l0"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0503" upper="3.0503" effort="80" velocity="1.74"/>
  </joint>
  <joint name="right_j1" type="revolute">
    <parent link="right_l0"/>
    <child link="right_l1"/>
    <origin xyz="0.081 0.05 0.237" rpy="-1.5707963267948966 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.8095" upper="2.2736" effort="80" velocity="1.328"/>
  </joint>
  <joint name="right_j2" type="revolute">
    <parent link="right_l1"/>
    <child link="right_l2"/>
    <origin xyz="0 -0.14 0.1425" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0426" upper="3.0426" effort="40" velocity="1.957"/>
  </joint>
  <joint name="right_j3" type="revolute">
    <parent link="right_l2"/>
    <child link="right_l3"/>
    <origin xyz="0 -0.042 0.26" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0439" upper="3.0439" effort="40" velocity="1.957"/>
  </joint>
  <joint name="right_j4" type="revolute">
    <parent link="right_l3"/>
    <child link="right_l4"/>
    <origin xyz="0 -0.125 -0.1265" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" effort="9" velocity="3.485"/>
  </joint>
  <joint name="right_j5" type="revolute">
    <parent link="right_l4"/>
    <child link="right_l5"/>
    <origin xyz="0 0.031 0.275" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" effort="9" velocity="3.485"/>
  </joint>
  <joint name="right_j6" type="revolute">
    <parent link="right_l5"/>
    <child link="right_l6"/>
    <origin xyz="0 -0.11 0.1053" rpy="-1.5707963267948966 -0.17453 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" effort="9" velocity="4.545"/>
  </joint>
  <link name="right_hand"/>
  <joint name="right_hand_joint" type="fixed">
    <parent link="right_l6"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.0245" rpy="0 0 1.5707963267948966"/>
  </joint>
</robot>
