<?xml version="1.0"?>
<!-- Joint damping 2 N m s/rad on 1.4e-4 kg m2 of distal inertia (M/B = 7e-5 s, as in the xArm 7 URDF): explicit RK4 at 1 kHz diverges. -->
<robot name="stiff_arm">
  <link name="base_link"><inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0.05 0 0"/><mass value="1.5"/><inertia ixx="0.003" iyy="0.003" izz="0.003" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="30" velocity="3"/><dynamics damping="2.0" friction="0.0"/></joint>
  <link name="link2"><inertial><origin xyz="0.05 0 0"/><mass value="1.2"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="30" velocity="3"/><dynamics damping="2.0" friction="0.0"/></joint>
  <link name="link3"><inertial><origin xyz="0.05 0 0"/><mass value="0.8"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="30" velocity="3"/><dynamics damping="2.0" friction="0.0"/></joint>
  <link name="link4"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/><inertia ixx="0.00014" iyy="0.00014" izz="0.00014" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-2.5" upper="2.5" effort="30" velocity="3"/><dynamics damping="2.0" friction="0.0"/></joint>
  <link name="link_eef"></link>
  <joint name="joint_eef" type="fixed"><parent link="link4"/><child link="link_eef"/><origin xyz="0.06 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
</robot>
