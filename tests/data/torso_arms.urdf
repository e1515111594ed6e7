<?xml version="1.0"?>
<!-- A mobile base with wheels, a torso lift, a head and two arms (the left one with a gripper finger): a branched tree like TIAGo or Talos. -->
<robot name="torso_arms">
  <link name="base_link"><inertial><origin xyz="0 0 0.1"/><mass value="20"/><inertia ixx="1" iyy="1" izz="1" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <link name="wheel_left_link"><inertial><origin xyz="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="wheel_left_joint" type="continuous"><parent link="base_link"/><child link="wheel_left_link"/><origin xyz="0 0.2 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
  <link name="wheel_right_link"><inertial><origin xyz="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="wheel_right_joint" type="continuous"><parent link="base_link"/><child link="wheel_right_link"/><origin xyz="0 -0.2 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
  <link name="torso_link"><inertial><origin xyz="0 0 0.2"/><mass value="8"/><inertia ixx="0.2" iyy="0.2" izz="0.1" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="torso_lift_joint" type="prismatic"><parent link="base_link"/><child link="torso_link"/><origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0.3" effort="500" velocity="0.1"/></joint>
  <link name="head_1_link"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="head_1_joint" type="revolute"><parent link="torso_link"/><child link="head_1_link"/><origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="head_2_link"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="head_2_joint" type="revolute"><parent link="head_1_link"/><child link="head_2_link"/><origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_left_1_link"><inertial><origin xyz="0.1 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_left_1_joint" type="revolute"><parent link="torso_link"/><child link="arm_left_1_link"/><origin xyz="0 0.25 0.35" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_left_2_link"><inertial><origin xyz="0.1 0 0"/><mass value="1.6"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_left_2_joint" type="revolute"><parent link="arm_left_1_link"/><child link="arm_left_2_link"/><origin xyz="0.05 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_left_3_link"><inertial><origin xyz="0.1 0 0"/><mass value="1.2"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_left_3_joint" type="revolute"><parent link="arm_left_2_link"/><child link="arm_left_3_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_left_4_link"><inertial><origin xyz="0.1 0 0"/><mass value="0.7999999999999998"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_left_4_joint" type="revolute"><parent link="arm_left_3_link"/><child link="arm_left_4_link"/><origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_left_tool_link"></link>
  <joint name="arm_left_tool_joint" type="fixed"><parent link="arm_left_4_link"/><child link="arm_left_tool_link"/><origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_right_1_link"><inertial><origin xyz="0.1 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_right_1_joint" type="revolute"><parent link="torso_link"/><child link="arm_right_1_link"/><origin xyz="0 -0.25 0.35" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_right_2_link"><inertial><origin xyz="0.1 0 0"/><mass value="1.6"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_right_2_joint" type="revolute"><parent link="arm_right_1_link"/><child link="arm_right_2_link"/><origin xyz="0.05 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_right_3_link"><inertial><origin xyz="0.1 0 0"/><mass value="1.2"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_right_3_joint" type="revolute"><parent link="arm_right_2_link"/><child link="arm_right_3_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_right_4_link"><inertial><origin xyz="0.1 0 0"/><mass value="0.7999999999999998"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="arm_right_4_joint" type="revolute"><parent link="arm_right_3_link"/><child link="arm_right_4_link"/><origin xyz="0.25 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="arm_right_tool_link"></link>
  <joint name="arm_right_tool_joint" type="fixed"><parent link="arm_right_4_link"/><child link="arm_right_tool_link"/><origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="50" velocity="2"/></joint>
  <link name="gripper_left_finger_link"><inertial><origin xyz="0 0 0"/><mass value="0.05"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="gripper_left_finger_joint" type="prismatic"><parent link="arm_left_tool_link"/><child link="gripper_left_finger_link"/><origin xyz="0.02 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
</robot>
