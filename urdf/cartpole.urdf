<?xml version="1.0"?>
<!--
  Cart-pole of the study (Section III, Table I): cart 1 kg on a prismatic x joint,
  pole as a point mass of 1 kg at l = 0.5 m from a revolute joint on the cart.
  q = [x, theta]. The pole axis is -y so that the mass sits at
  (x + l sin(theta), -l cos(theta)): theta = 0 hangs down, theta = pi is upright,
  matching D = [[mc + mp, mp l cos(theta)], [mp l cos(theta), mp l^2]] and
  G = [0, mp g l sin(theta)] (eq 4).
-->
<robot name="cartpole">
  <material name="cart_grey"><color rgba="0.45 0.45 0.50 1"/></material>
  <material name="pole_red"><color rgba="0.80 0.25 0.20 1"/></material>

  <link name="world"/>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><box size="0.30 0.15 0.12"/></geometry>
      <material name="cart_grey"/>
    </visual>
  </link>
  <link name="pole">
    <inertial>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.5"/></geometry>
      <material name="pole_red"/>
    </visual>
  </link>
  <link name="pole_tip"/>

  <joint name="cart" type="prismatic">
    <parent link="world"/>
    <child link="cart"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="10" velocity="100"/>
  </joint>
  <joint name="pole" type="revolute">
    <parent link="cart"/>
    <child link="pole"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-12.5664" upper="12.5664" effort="0" velocity="100"/>
  </joint>
  <joint name="pole_tip_fixed" type="fixed">
    <parent link="pole"/>
    <child link="pole_tip"/>
    <origin xyz="0 0 -0.5" rpy="0 0 0"/>
  </joint>
</robot>
