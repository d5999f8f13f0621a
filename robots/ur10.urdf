<?xml version="1.0"?>
<!-- Universal Robots UR10 (CB3), written for Twinguard from Universal Robots' published kinematic
     and dynamic data: the DH parameters d1 = 0.1273, a2 = -0.612, a3 = -0.5723, d4 = 0.163941,
     d5 = 0.1157, d6 = 0.0922 m, the shoulder and elbow offsets 0.220941 / -0.1719 / 0.1149 m that
     make up d4, the link masses 7.1 / 12.7 / 4.27 / 2.0 / 2.0 / 0.365 kg, and the data sheet's
     joint ranges (+-360 deg), speeds (120 deg/s base and shoulder, 180 deg/s the others) and
     torques (330 / 330 / 150 / 54 / 54 / 54 N m). Link frames and joint axes follow the layout of
     ROS-Industrial's ur_description, so that joint values mean the same as on the real arm and
     in ROS. Collision geometry: cylinders around each tube and joint housing (sizes from the
     data sheet's drawings, rounded up). Inertias are those of solid cylinders of the same size.
     Tool frame "tool": z out of the flange, like ROS's tool0. -->
<robot name="ur10">
  <material name="ur_blue"><color rgba="0.45 0.62 0.80 1"/></material>
  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.013825" ixy="0" ixz="0" iyy="0.013825" iyz="0" izz="0.01805"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.095" length="0.12"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.095" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="330" velocity="2.0944"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0.05 0" rpy="0 0 0"/>
      <mass value="7.1"/>
      <inertia ixx="0.0335475" ixy="0" ixz="0" iyy="0.0335475" iyz="0" izz="0.028755"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.18"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.18"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0.11 0" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.09" length="0.22"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.11 0" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.09" length="0.22"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.220941 0" rpy="0 1.57079633 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="330" velocity="2.0944"/>
  </joint>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0 0 0.306" rpy="0 0 0"/>
      <mass value="12.7"/>
      <inertia ixx="0.414252" ixy="0" ixz="0" iyy="0.414252" iyz="0" izz="0.0357187"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.306" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.612"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.306" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.612"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.086 0.612" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.075" length="0.172"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.086 0.612" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.075" length="0.172"/></geometry>
    </collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1719 0.612" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="150" velocity="3.1416"/>
  </joint>
  <link name="forearm_link">
    <inertial>
      <origin xyz="0 0 0.286" rpy="0 0 0"/>
      <mass value="4.27"/>
      <inertia ixx="0.120388" ixy="0" ixz="0" iyy="0.120388" iyz="0" izz="0.007686"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.286" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.5723"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.286" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.5723"/></geometry>
    </collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.5723" rpy="0 1.57079633 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="54" velocity="3.1416"/>
  </joint>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0.057 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00345417" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.00345417"/>
    </inertial>
    <visual>
      <origin xyz="0 0.057 0" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.05" length="0.115"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.057 0" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.05" length="0.115"/></geometry>
    </collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.1149 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="54" velocity="3.1416"/>
  </joint>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.058" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00349267" ixy="0" ixz="0" iyy="0.00349267" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.058" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.116"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.058" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.116"/></geometry>
    </collision>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.1157" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="54" velocity="3.1416"/>
  </joint>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0.046 0" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.000442228" ixy="0" ixz="0" iyy="0.000369562" iyz="0" izz="0.000442228"/>
    </inertial>
    <visual>
      <origin xyz="0 0.046 0" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.045" length="0.092"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.046 0" rpy="-1.57079633 0 0"/>
      <geometry><cylinder radius="0.045" length="0.092"/></geometry>
    </collision>
  </link>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool"/>
    <origin xyz="0 0.0922 0" rpy="-1.57079633 0 0"/>
  </joint>
</robot>
