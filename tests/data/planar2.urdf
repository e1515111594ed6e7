<?xml version="1.0"?>
<!-- Two-link planar arm moving in the vertical x-z plane (joints about world -y... here +y).
     Link i: length l_i along its x axis, mass m_i at distance r_i, inertia Izz_i about its COM
     (axis of rotation y). Used for closed-form checks of h(q, qd) and pI_p. -->
<robot name="planar2">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.3 0 0"/><mass value="2.0"/>
      <inertia ixx="0.001" iyy="0.06" izz="0.06" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0.5"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1" upper="3.1" effort="200" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.2"/>
      <inertia ixx="0.0005" iyy="0.025" izz="0.025" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.6 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1" upper="3.1" effort="100" velocity="3"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_mount" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="0.45 0 0"/>
  </joint>
</robot>
