<?xml version="1.0"?>
<!-- The two-link SCARA arm of Moura, Elmali and Olgac (1997), Section 8, eq. (51).
     Links are slender rods: l = 0.3 m, centre of mass at lg = 0.15 m, m = 5 kg,
     I0 = m*l^2/12 = 0.0375 kg*m^2 about the centre of mass (about the rod's own axis: 0).
     Both joints turn about the vertical z axis, so gravity exerts no joint torque.
     Only the rigid-body data lives here; the viscous friction (5.5 N*m*s) lives in
     smcspo_gym/robots.py. -->
<robot name="scara">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.1"/></geometry>
      <material name="grey"/></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0375" iyz="0" izz="0.0375"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.025" length="0.3"/></geometry>
      <material name="orange"/></visual>
  </link>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="10"/><dynamics damping="0" friction="0"/></joint>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0375" iyz="0" izz="0.0375"/></inertial>
    <visual><origin xyz="0.15 0 0.05" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry>
      <material name="blue"/></visual>
  </link>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="50" velocity="10"/><dynamics damping="0" friction="0"/></joint>
  <link name="payload">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><sphere radius="0.03"/></geometry>
      <material name="orange"/></visual>
  </link>
  <joint name="payload_mount" type="fixed"><parent link="link2"/><child link="payload"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/></joint>
</robot>
