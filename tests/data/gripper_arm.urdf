<?xml version="1.0"?>
<!-- A 6-joint arm with a parallel gripper (second finger mimics the first), an
     under-actuated finger whose tip mimics its knuckle, and base clutter: a sensor link with a
     non-PSD inertia (as in TIAGo) and a joint with lower = upper = 0 and zero effort/velocity. -->
<robot name="gripper_arm">
  <link name="base_link"><inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="3.0"/><inertia ixx="0.03" iyy="0.036000000000000004" izz="0.024" ixy="0.003" iyz="0" ixz="0.0015"/></inertial></link>
  <joint name="shoulder_pan_joint" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.15" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" effort="150.0" velocity="3.0"/></joint>
  <link name="link2"><inertial><origin xyz="0 0 0.2" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.04" iyy="0.048" izz="0.032" ixy="0.004" iyz="0" ixz="0.002"/></inertial></link>
  <joint name="shoulder_lift_joint" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0.1 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/><limit lower="-3.1" upper="3.1" effort="75.0" velocity="3.0"/></joint>
  <link name="link3"><inertial><origin xyz="0 0 0.18" rpy="0 0 0"/><mass value="2.5"/><inertia ixx="0.025" iyy="0.03" izz="0.02" ixy="0.0025" iyz="0" ixz="0.00125"/></inertial></link>
  <joint name="elbow_joint" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 -0.05 0.4" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3.1" upper="3.1" effort="50.0" velocity="3.0"/></joint>
  <link name="link4"><inertial><origin xyz="0 0.03 0" rpy="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" iyy="0.012" izz="0.008" ixy="0.001" iyz="0" ixz="0.0005"/></inertial></link>
  <joint name="wrist_1_joint" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0 0 0.38" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/><limit lower="-3.1" upper="3.1" effort="37.5" velocity="3.0"/></joint>
  <link name="link5"><inertial><origin xyz="0 0 0.03" rpy="0 0 0"/><mass value="0.8"/><inertia ixx="0.008" iyy="0.009600000000000001" izz="0.0064" ixy="0.0008" iyz="0" ixz="0.0004"/></inertial></link>
  <joint name="wrist_2_joint" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0 0.09 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" effort="30.0" velocity="3.0"/></joint>
  <link name="link6"><inertial><origin xyz="0 0.02 0" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.003" iyy="0.0036" izz="0.0024" ixy="0.0003" iyz="0" ixz="0.00015"/></inertial></link>
  <joint name="wrist_3_joint" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0.09" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3.1" upper="3.1" effort="25.0" velocity="3.0"/></joint>
  <link name="flange"></link>
  <joint name="flange_fixed" type="fixed"><parent link="link6"/><child link="flange"/><origin xyz="0 0.08 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="tool0"></link>
  <joint name="tool0_fixed" type="fixed"><parent link="flange"/><child link="tool0"/><origin xyz="0 0 0.01" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="gripper_body"><inertial><origin xyz="0 0 0.04" rpy="0 0 0"/><mass value="0.6"/><inertia ixx="0.0008" iyy="0.0008" izz="0.0005" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="gripper_mount" type="fixed"><parent link="flange"/><child link="gripper_body"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="left_finger"><inertial><origin xyz="0 0.01 0.02" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="2e-05" iyy="2e-05" izz="1e-05" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="finger_joint1" type="prismatic"><parent link="gripper_body"/><child link="left_finger"/><origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="right_finger"><inertial><origin xyz="0 -0.01 0.02" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="2e-05" iyy="2e-05" izz="1e-05" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="finger_joint2" type="prismatic"><parent link="gripper_body"/><child link="right_finger"/><origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/><mimic joint="finger_joint1"/></joint>
  <link name="knuckle"><inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.04"/><inertia ixx="1e-05" iyy="1.2e-05" izz="8e-06" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="knuckle_joint" type="revolute"><parent link="gripper_body"/><child link="knuckle"/><origin xyz="0.03 0 0.08" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="1.2" effort="5" velocity="2.0"/></joint>
  <link name="fingertip"><inertial><origin xyz="0 0.004 0.015" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="4e-06" iyy="5e-06" izz="3e-06" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="fingertip_joint" type="revolute"><parent link="knuckle"/><child link="fingertip"/><origin xyz="0 0 0.045" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1.5" upper="1.0" effort="5" velocity="2.0"/><mimic joint="knuckle_joint" multiplier="-0.8" offset="0.1"/></joint>
  <link name="fingertip_pad"></link>
  <joint name="pad_fixed" type="fixed"><parent link="fingertip"/><child link="fingertip_pad"/><origin xyz="0 0 0.03" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="antenna"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="0.01"/><inertia ixx="2.371e-08" iyy="2.833e-08" izz="3.849e-08" ixy="6.119e-08" iyz="7.74e-09" ixz="1.179e-08"/></inertial></link>
  <joint name="antenna_fixed" type="fixed"><parent link="base_link"/><child link="antenna"/><origin xyz="0.1 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="camera"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" iyz="0" ixz="0"/></inertial></link>
  <joint name="camera_joint" type="revolute"><parent link="base_link"/><child link="camera"/><origin xyz="-0.1 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0" effort="0" velocity="0"/></joint>
</robot>
