<?xml version="1.0"?>
<!-- Light X-quadrotor, 1.5 kg (1.0 kg body, 4 x 0.05 kg arms, 4 x 0.075 kg motors); under-actuated: 4 parallel thrust axes. -->
<robot name="quad_x">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.002175" ixy="0" ixz="0" iyy="0.002175" iyz="0" izz="0.00375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.15 0.15 0.06"/></geometry>
      <material name="body"><color rgba="0.2 0.3 0.8 1"/></material>
    </visual>
  </link>
  <link name="arm_1">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="3.33333e-06" ixy="0" ixz="0" iyy="0.000168333" iyz="0" izz="0.000168333"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_1_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_1"/>
    <origin xyz="0 0 0" rpy="0 0 0.785398163"/>
  </joint>
  <link name="rotor_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="1.3125e-05" ixy="0" ixz="0" iyy="1.3125e-05" iyz="0" izz="1.5e-05"/>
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
    <origin xyz="0.2 0 0.03" rpy="0 0 0"/>
  </joint>
  <link name="arm_2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="3.33333e-06" ixy="0" ixz="0" iyy="0.000168333" iyz="0" izz="0.000168333"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_2_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_2"/>
    <origin xyz="0 0 0" rpy="0 0 2.35619449"/>
  </joint>
  <link name="rotor_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="1.3125e-05" ixy="0" ixz="0" iyy="1.3125e-05" iyz="0" izz="1.5e-05"/>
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
    <origin xyz="0.2 0 0.03" rpy="-0 0 0"/>
  </joint>
  <link name="arm_3">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="3.33333e-06" ixy="0" ixz="0" iyy="0.000168333" iyz="0" izz="0.000168333"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_3_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_3"/>
    <origin xyz="0 0 0" rpy="0 0 3.92699082"/>
  </joint>
  <link name="rotor_3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="1.3125e-05" ixy="0" ixz="0" iyy="1.3125e-05" iyz="0" izz="1.5e-05"/>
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
    <origin xyz="0.2 0 0.03" rpy="0 0 0"/>
  </joint>
  <link name="arm_4">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="3.33333e-06" ixy="0" ixz="0" iyy="0.000168333" iyz="0" izz="0.000168333"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.02 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="arm_4_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_4"/>
    <origin xyz="0 0 0" rpy="0 0 5.49778714"/>
  </joint>
  <link name="rotor_4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="1.3125e-05" ixy="0" ixz="0" iyy="1.3125e-05" iyz="0" izz="1.5e-05"/>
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
    <origin xyz="0.2 0 0.03" rpy="-0 0 0"/>
  </joint>
  <!-- Rotor parameters, read by cosim.urdf (Pinocchio ignores unknown tags).
       thrust along the rotor frame +z, 0 <= thrust <= thrust_max [N];
       reaction torque = -direction * torque_coefficient * thrust about +z [N m];
       thrust = thrust_coefficient * omega^2 [N s^2/rad^2]. -->
  <cosim_rotor link="rotor_1" direction="1" thrust_max="8.0" thrust_coefficient="1.2e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_2" direction="-1" thrust_max="8.0" thrust_coefficient="1.2e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_3" direction="1" thrust_max="8.0" thrust_coefficient="1.2e-05" torque_coefficient="0.016"/>
  <cosim_rotor link="rotor_4" direction="-1" thrust_max="8.0" thrust_coefficient="1.2e-05" torque_coefficient="0.016"/>
</robot>
