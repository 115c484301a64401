<?xml version="1.0"?>
<!--
  The rins dual-axis gimbal (REP-103 axes; lengths in metres).

  base_link (the vehicle: x forward, y left, z up)
    joint rins_outer: revolute about base_link x, the ROLL axis      -> link rins_outer
    joint rins_inner: revolute about rins_outer z, the YAW axis      -> link rins_imu

  so rot_vehicle_imu = Rx(outer) * Rz(inner), as GimbalState.orientation and /tf carry it.
  Both joints turn without end stops (the 16-step sequence turns through 180 deg and back;
  a user sequence may accumulate turns), so they are 'continuous'. The visual geometry is a
  sketch: a mounting plate, the outer ring, and the sensor block with its x (red), y (green)
  and z (blue) faces marked.
-->
<robot name="rins_gimbal">
  <material name="plate"><color rgba="0.35 0.35 0.38 1.0"/></material>
  <material name="ring"><color rgba="0.75 0.62 0.20 1.0"/></material>
  <material name="block"><color rgba="0.80 0.80 0.82 1.0"/></material>
  <material name="x"><color rgba="0.85 0.15 0.15 1.0"/></material>
  <material name="y"><color rgba="0.15 0.70 0.15 1.0"/></material>
  <material name="z"><color rgba="0.15 0.30 0.85 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.22" rpy="0 0 0"/>
      <geometry><box size="0.50 0.40 0.02"/></geometry>
      <material name="plate"/>
    </visual>
    <!-- the two bearing posts of the outer (roll) axis -->
    <visual>
      <origin xyz="0.22 0 -0.10" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.22"/></geometry>
      <material name="plate"/>
    </visual>
    <visual>
      <origin xyz="-0.22 0 -0.10" rpy="0 0 0"/>
      <geometry><box size="0.03 0.06 0.22"/></geometry>
      <material name="plate"/>
    </visual>
  </link>

  <joint name="rins_outer" type="continuous">
    <parent link="base_link"/>
    <child link="rins_outer"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>

  <link name="rins_outer">
    <!-- the outer ring, in the y-z plane around the roll axis -->
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.19" length="0.03"/></geometry>
      <material name="ring"/>
    </visual>
    <!-- the shaft of the inner (yaw) axis -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.36"/></geometry>
      <material name="ring"/>
    </visual>
  </link>

  <joint name="rins_inner" type="continuous">
    <parent link="rins_outer"/>
    <child link="rins_imu"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="rins_imu">
    <visual>
      <geometry><box size="0.16 0.16 0.16"/></geometry>
      <material name="block"/>
    </visual>
    <visual>
      <origin xyz="0.081 0 0"/>
      <geometry><box size="0.002 0.10 0.10"/></geometry>
      <material name="x"/>
    </visual>
    <visual>
      <origin xyz="0 0.081 0"/>
      <geometry><box size="0.10 0.002 0.10"/></geometry>
      <material name="y"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.081"/>
      <geometry><box size="0.10 0.10 0.002"/></geometry>
      <material name="z"/>
    </visual>
  </link>
</robot>
