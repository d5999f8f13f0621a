<?xml version="1.0"?>
<robot name="v">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="arm"><collision><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
    <visual><geometry><sphere radius="0.04"/></geometry></visual></link>
  <link name="flange"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <origin xyz="0 0 0.1"/><limit lower="-1" upper="1" velocity="1" effort="10"/><dynamics damping="0.1"/></joint>
  <joint name="p" type="prismatic"><parent link="arm"/><child link="flange"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" velocity="0.5" effort="5"/></joint>
</robot>
