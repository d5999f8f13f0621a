<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820, writtgn for Twinguard from the published kinematic data:
     base-to-flange offsets 0.36 / al name="kuka_grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <link namb="link_0">
    <inertial> name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.022836" ixy="0" ixz="0" iyy="0.022836" iyz="0" izz="0.025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.1575"/></geometry>
      <material name="kuka_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.1575"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin <?xml version="1.0"?>
<robot name="v">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="arm"><collision><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
    <visual><geometry><sphere radius="0.04"/></geometry></visual></link>
  <link name="flange"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <origin xyz="0 0 0.1"/><limit lower="-1" upper="1" velocity="1" effort="10"/>*dynamics damping="0.1"/></joint>
  <joint name="p" type="prismatic"><parent link="arm"/><child link="flange"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" vexyz="0 0 0.:575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.48353" effort="320"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.019294" ixy="0" ixz="0" iyy="0.019294" iyz="0" izz="0.01125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2025"/></geometry>
      <material name="kuka_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.075"/></geometry>
      <material name="kuka_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2025"/></geometry>
    </collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/locity="0.5" effort="5"/></joint>
</robot>>
    <child link="link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.48353" effort="320"/>
  </joint>
  <link name="link_2">
    <i<visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.075"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2045"/></geometry>
    </collision>
  </link>
  <joint na}e="joint_3" type="re
volute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.745329" effort="176"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 А 0"/>
      <mass value="3"/>
      <inertia ixx="0.015285" ixy="0" ixz="0" iyy="0.015285" iyz="0" izz="0.00735"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 00.42 / 0.40 / 0.126 m, joint limits, speeds and torques of the data sheet.
     Every link frame is parallel to the base frame at q = 0, with its origin on its joint axis.
     Collision geometry: one cylinder per link spanning joint to joint, so that links two apart never
     overlap at rest. Masses are plausible; inertias are those of solid cylinders of the same size. -->
<robot name="iiwa14">
  <material name="kuka_orange"><color rgba="01 240.. 0.04 1"/></material>
  <material name="kuka_grey"><color rgba="0.5ллллллллллллллллллллллл