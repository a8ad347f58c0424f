<?xml version="1.0"?>
<!-- Fully actuated hexarotor, 4.5 kg (3 kg body, 6 x 0.1 kg arms, 6 x 0.15 kg motors), rotors tilted +-30 deg about their arms (alternating) so the 6x6 allocation matrix has full rank. -->
<robot name="hex_tilted">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.1"/></geometry>
      <material name="body"><color rgba="0.2 0.3 0.8 1"/></material>
    </visual>
  </link>
  <link name="arm_1">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6.66667e-06" ixy="0" ixz="0" iyy="0.00102417" iyz="0" izz="0.00102417"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_1_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.625e-05" ixy="0" ixz="0" iyy="2.625e-05" iyz="0" izz="3e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
      <material name="prop"><color rgba="0.9 0.4 0.1 0.6"/></material>
    </visual>
  </link>
  <joint name="rotor_1_joint" type="fixed">
    <parent link="arm_1"/>
    <child link="rotor_1"/>
    <origin xyz="0.35 0 0.03" rpy="0.523598776 0 0"/>
  </joint>
  <link name="arm_2">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6.66667e-06" ixy="0" ixz="0" iyy="0.00102417" iyz="0" izz="0.00102417"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_2_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_2"/>
    <origin xyz="0 0 0" rpy="0 0 1.04719755"/>
  </joint>
  <link name="rotor_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.625e-05" ixy="0" ixz="0" iyy="2.625e-05" iyz="0" izz="3e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
      <material name="prop"><color rgba="0.9 0.4 0.1 0.6"/></material>
    </visual>
  </link>
  <joint name="rotor_2_joint" type="fixed">
    <parent link="arm_2"/>
    <child link="rotor_2"/>
    <origin xyz="0.35 0 0.03" rpy="-0.523598776 0 0"/>
  </joint>
  <link name="arm_3">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6.66667e-06" ixy="0" ixz="0" iyy="0.00102417" iyz="0" izz="0.00102417"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_3_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_3"/>
    <origin xyz="0 0 0" rpy="0 0 2.0943951"/>
  </joint>
  <link name="rotor_3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.625e-05" ixy="0" ixz="0" iyy="2.625e-05" iyz="0" izz="3e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
      <material name="prop"><color rgba="0.9 0.4 0.1 0.6"/></material>
    </visual>
  </link>
  <joint name="rotor_3_joint" type="fixed">
    <parent link="arm_3"/>
    <child link="rotor_3"/>
    <origin xyz="0.35 0 0.03" rpy="0.523598776 0 0"/>
  </joint>
  <link name="arm_4">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6.66667e-06" ixy="0" ixz="0" iyy="0.00102417" iyz="0" izz="0.00102417"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_4_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_4"/>
    <origin xyz="0 0 0" rpy="0 0 3.14159265"/>
  </joint>
  <link name="rotor_4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.625e-05" ixy="0" ixz="0" iyy="2.625e-05" iyz="0" izz="3e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
      <material name="prop"><color rgba="0.9 0.4 0.1 0.6"/></material>
    </visual>
  </link>
  <joint name="rotor_4_joint" type="fixed">
    <parent link="arm_4"/>
    <child link="rotor_4"/>
    <origin xyz="0.35 0 0.03" rpy="-0.523598776 0 0"/>
  </joint>
  <link name="arm_5">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6.66667e-06" ixy="0" ixz="0" iyy="0.00102417" iyz="0" izz="0.00102417"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_5_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_5"/>
    <origin xyz="0 0 0" rpy="0 0 4.1887902"/>
  </joint>
  <link name="rotor_5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.625e-05" ixy="0" ixz="0" iyy="2.625e-05" iyz="0" izz="3e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
      <material name="prop"><color rgba="0.9 0.4 0.1 0.6"/></material>
    </visual>
  </link>
  <joint name="rotor_5_joint" type="fixed">
    <parent link="arm_5"/>
    <child link="rotor_5"/>
    <origin xyz="0.35 0 0.03" rpy="0.523598776 0 0"/>
  </joint>
  <link name="arm_6">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="6.66667e-06" ixy="0" ixz="0" iyy="0.00102417" iyz="0" izz="0.00102417"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <geometry><box size="0.35 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_6_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_6"/>
    <origin xyz="0 0 0" rpy="0 0 5.23598776"/>
  </joint>
  <link name="rotor_6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2.625e-05" ixy="0" ixz="0" iyy="2.625e-05" iyz="0" izz="3e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.01"/></geometry>
      <material name="prop"><color rgba="0.9 0.4 0.1 0.6"/></material>
    </visual>
  </link>
  <joint name="rotor_6_joint" type="fixed">
    <parent link="arm_6"/>
    <child link="rotor_6"/>
    <origin xyz="0.35 0 0.03" rpy="-0.523598776 0 0"/>
  </joint>
  <!-- Rotor parameters, read by cosim.urdf (Pinocchio ignores unknown tags).
       thrust along the rotor frame +z, 0 <= thrust <= thrust_max [N];
       reaction torque = -direction * torque_coefficient * thrust about +z [N m];
       thrust = thrust_coefficient * omega^2 [N s^2/rad^2]. -->
  <cosim_rotor link="rotor_1" direction="1" thrust_max="25.0" thrust_coefficient="3e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_2" direction="-1" thrust_max="25.0" thrust_coefficient="3e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_3" direction="1" thrust_max="25.0" thrust_coefficient="3e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_4" direction="-1" thrust_max="25.0" thrust_coefficient="3e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_5" direction="1" thrust_max="25.0" thrust_coefficient="3e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_6" direction="-1" thrust_max="25.0" thrust_coefficient="3e-05" torque_coefficient="0.016"/>
</robot>
