<?xml version="1.0"?>
<!--
  RABBIT, the planar five-link walker (Chevallereau et al., IEEE Control Systems
  Magazine 2003; Westervelt, Grizzle et al., Feedback Control of Dynamic Bipedal Robot
  Locomotion, 2007).

  All links move in the sagittal x-z plane; every joint turns about +y. A link's
  centre of mass lies on its own +z axis, and only its y-y inertia is non-zero.
  Torso pitch 0 points the torso up; a leg points down when its hip angle is near pi.

  The planar base is three unactuated joints (base_x, base_z, base_pitch) on massless
  links, so the configuration is q = [x, z, pitch, q1R, q2R, q1L, q2L] with nq = nv = 7.
  Base point = hip. Revolute joints (not "continuous") keep one configuration entry
  per joint in Pinocchio.

  Actuation: each actuated joint has a transmission with gear reduction 50. The
  <rotorInertia> element (kg m^2, motor side) is read by fivelink.model: reflected
  through the gear it adds 50^2 * 3.32e-4 = 0.83 kg m^2 to the diagonal of D(q)
  (Pinocchio model.armature). Standard URDF parsers ignore it.
-->
<robot name="five_link_walker">
  <material name="torso_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="right_blue"><color rgba="0.20 0.40 0.80 1"/></material>
  <material name="left_orange"><color rgba="0.90 0.50 0.15 1"/></material>

  <link name="world"/>
  <link name="base_x_link"/>
  <link name="base_z_link"/>

  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="base_z" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base_z_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="base_pitch" type="revolute">
    <parent link="base_z_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="0" velocity="100"/>
  </joint>

  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.315" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.63"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>

  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.40"/></geometry>
      <material name="right_blue"/>
    </visual>
  </link>
  <link name="right_shin">
    <inertial>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.40"/></geometry>
      <material name="right_blue"/>
    </visual>
  </link>
  <link name="right_toe"/>

  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <mass value="6.8"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.40"/></geometry>
      <material name="left_orange"/>
    </visual>
  </link>
  <link name="left_shin">
    <inertial>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <mass value="3.2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.40"/></geometry>
      <material name="left_orange"/>
    </visual>
  </link>
  <link name="left_toe"/>

  <joint name="q1_right" type="revolute">
    <parent link="torso"/>
    <child link="right_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="500" velocity="100"/>
  </joint>
  <joint name="q2_right" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shin"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="500" velocity="100"/>
  </joint>
  <joint name="right_toe_fixed" type="fixed">
    <parent link="right_shin"/>
    <child link="right_toe"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
  </joint>

  <joint name="q1_left" type="revolute">
    <parent link="torso"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="500" velocity="100"/>
  </joint>
  <joint name="q2_left" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shin"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="500" velocity="100"/>
  </joint>
  <joint name="left_toe_fixed" type="fixed">
    <parent link="left_shin"/>
    <child link="left_toe"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
  </joint>

  <transmission name="q1_right_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="q1_right"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="q1_right_motor">
      <mechanicalReduction>50</mechanicalReduction>
      <rotorInertia>3.32e-4</rotorInertia>
    </actuator>
  </transmission>
  <transmission name="q2_right_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="q2_right"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="q2_right_motor">
      <mechanicalReduction>50</mechanicalReduction>
      <rotorInertia>3.32e-4</rotorInertia>
    </actuator>
  </transmission>
  <transmission name="q1_left_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="q1_left"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="q1_left_motor">
      <mechanicalReduction>50</mechanicalReduction>
      <rotorInertia>3.32e-4</rotorInertia>
    </actuator>
  </transmission>
  <transmission name="q2_left_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="q2_left"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="q2_left_motor">
      <mechanicalReduction>50</mechanicalReduction>
      <rotorInertia>3.32e-4</rotorInertia>
    </actuator>
  </transmission>
</robot>
