<?xml version="1.0"?>
<!-- planar four-bar linkage in the x-z plane, SI units -->
<robot name="fourbar">
  <link name="ground"/>
  <joint name="crank_joint" type="revolute">
    <parent link="ground"/>
    <child link="crank"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="crank">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="0.0010000000000000002" iyz="0" izz="0.0010100000000000003"/>
    </inertial>
  </link>
  <joint name="coupler_joint" type="revolute">
    <parent link="crank"/>
    <child link="coupler"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="coupler">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="2.0833333333333333e-05" ixy="0" ixz="0" iyy="0.02552083333333333" iyz="0" izz="0.025541666666666664"/>
    </inertial>
  </link>
  <joint name="rocker_joint" type="revolute">
    <parent link="ground"/>
    <child link="rocker"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="rocker">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="0.009375" iyz="0" izz="0.009389999999999999"/>
    </inertial>
  </link>
</robot>
