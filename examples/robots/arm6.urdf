<?xml version="1.0"?>
<!-- A made-up 6-joint arm exercising what motorcap reads from URDF: revolute and
     prismatic joints, odd axes, rpy origins, rotated inertial frames, products of
     inertia, fixed joints whose links are merged, a side branch, <limit> and <dynamics>. -->
<robot name="arm6">
  <link name="world_base">
    <inertial><origin xyz="0 0 0.05"/><mass value="5.0"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="pedestal"/>
  <joint name="bolt" type="fixed">
    <parent link="world_base"/><child link="pedestal"/><origin xyz="0.1 -0.05 0.3" rpy="0 0 0.2"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.01 0.02 0.15" rpy="0.1 0.2 0.3"/><mass value="3.2"/>
      <inertia ixx="0.031" iyy="0.028" izz="0.012" ixy="0.001" ixz="-0.002" iyz="0.0015"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="pedestal"/><child link="l1"/><origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="120" velocity="2.5"/><dynamics damping="0.5" friction="1.2"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.2 0.0 0.03" rpy="0 0.3 0"/><mass value="4.5"/>
      <inertia ixx="0.012" iyy="0.09" izz="0.085" ixy="0.002" ixz="0.003" iyz="-0.001"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.05 0 0.25" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="150" velocity="2.0"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0.15 0.01 0" rpy="0.2 -0.1 0.4"/><mass value="2.1"/>
      <inertia ixx="0.006" iyy="0.04" izz="0.038" ixy="0" ixz="0.0005" iyz="0"/></inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0" rpy="0 0 -0.3"/><axis xyz="0.1 0.2 0.97"/>
    <limit lower="-2.5" upper="2.5" effort="80" velocity="3.0"/>
  </joint>
  <link name="slide">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.8"/>
      <inertia ixx="0.001" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j4" type="prismatic">
    <parent link="l3"/><child link="slide"/><origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.1" upper="0.2" effort="300" velocity="0.5"/>
  </joint>
  <link name="sensor">
    <inertial><origin xyz="0 0.02 0"/><mass value="0.3"/>
      <inertia ixx="0.0002" iyy="0.0002" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="slide"/><child link="sensor"/><origin xyz="0.02 0.03 0.04" rpy="0.3 0 0"/>
  </joint>
  <link name="l5">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.6"/>
      <inertia ixx="0.0008" iyy="0.0008" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="sensor"/><child link="l5"/><origin xyz="0 0 0.08" rpy="-1.5707963267948966 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.8" upper="1.8" effort="20" velocity="4.0"/>
  </joint>
  <link name="l6">
    <inertial><origin xyz="0.01 0 0.02"/><mass value="0.4"/>
      <inertia ixx="0.0004" iyy="0.0005" izz="0.0003" ixy="0.00001" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="l5"/><child link="l6"/><origin xyz="0 0 0.06" rpy="0 0 0.5"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5.0"/>
  </joint>
  <link name="tool0">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.25"/>
      <inertia ixx="0.0001" iyy="0.0001" izz="0.00005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="flange" type="fixed">
    <parent link="l6"/><child link="tool0"/><origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
</robot>
