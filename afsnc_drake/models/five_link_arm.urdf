<?xml version="1.0"?>
<!--
  Planar 5-link point-mass arm in the vertical x-z plane, written by
  afsnc_drake.model.models_gen. Point masses (kg) at the distal link ends: 0.5, 0.5, 0.5, 0.5, 0.5.
  Link lengths (m): 0.5, 0.5, 0.5, 0.5, 0.5.
  Angles from the horizontal (+x), joint i > 1 relative to link i-1; axes -y, so a
  positive angle lifts the tip. The links themselves carry no mass.
-->
<robot name="five_link_arm">
  <link name="base">
    <visual>
      <geometry><box size="0.1 0.1 0.1"/></geometry>
      <material name="grey"><color rgba="0.4 0.4 0.4 1"/></material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link1_color"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link2_color"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link3_color"><color rgba="0.2 0.7 0.3 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link4_color"><color rgba="0.7 0.2 0.6 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link5_color"><color rgba="0.8 0.7 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="dark"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0.0 0.0 0.0"/>
  </joint>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <joint name="joint5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <transmission name="t1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1"/>
  </transmission>
  <transmission name="t2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor2"/>
  </transmission>
  <transmission name="t3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor3"/>
  </transmission>
  <transmission name="t4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor4"/>
  </transmission>
  <transmission name="t5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor5"/>
  </transmission>
</robot>
