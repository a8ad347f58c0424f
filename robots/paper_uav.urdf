<?xml version="1.0"?>
<!-- The paper's UAV (Wang, Fang, Li, Drones 2024, Table 1): a single 5 kg rigid body with
     inertia diag(0.1, 0.1, 0.1) kg m^2 about its centre of mass at the body origin.
     Driven by a 6-DoF generalized force (actuation = "generalized"); the arms and rotor discs
     are visual only. -->
<robot name="paper_uav">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.1"/></geometry>
      <material name="body"><color rgba="0.8 0.2 0.2 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0.785398163"/>
      <geometry><box size="0.8 0.03 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 -0.785398163"/>
      <geometry><box size="0.8 0.03 0.02"/></geometry>
      <material name="arm"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
</robot>
