<?xml version="1.0"?>
<!-- Onshape-to-robot style export of a planar four-bar (x-z plane). The loop is cut at the
     coupler-rocker revolute mate 'closing_pin': frames closing_pin_1/_2 at the pin and
     closing_pin_1_z/_2_z 0.1 m along its axis (y). Meshes are not shipped.
     Zero = the Onshape assembly pose (closed): the crank at 1.05 rad. -->
<robot name="fourbar">
  <link name="ground">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/ground.stl"/>
      </geometry>
      <material name="ground_material">
        <color rgba="0.6 0.6 0.6 1.0"/>
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/ground.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="crank_joint" type="continuous">
    <parent link="ground"/>
    <child link="crank"/>
    <origin xyz="0.0 0 0" rpy="0 1.05 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="crank">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/crank.stl"/>
      </geometry>
      <material name="crank_material">
        <color rgba="0.6 0.6 0.6 1.0"/>
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/crank.stl"/>
      </geometry>
    </collision>
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="0.0010000000000000002" iyz="0" izz="0.0010100000000000003"/>
    </inertial>
  </link>
  <joint name="coupler_joint" type="revolute">
    <parent link="crank"/>
    <child link="coupler"/>
    <origin xyz="0.1 0 0" rpy="0 -0.5910640020058107 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="coupler">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/coupler.stl"/>
      </geometry>
      <material name="coupler_material">
        <color rgba="0.6 0.6 0.6 1.0"/>
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/coupler.stl"/>
      </geometry>
    </collision>
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="2.0833333333333333e-05" ixy="0" ixz="0" iyy="0.02552083333333333" iyz="0" izz="0.025541666666666664"/>
    </inertial>
  </link>
  <joint name="rocker_joint" type="revolute">
    <parent link="ground"/>
    <child link="rocker"/>
    <origin xyz="0.3 0 0" rpy="0 1.3138146460388207 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-20.0" upper="20.0" effort="1000.0" velocity="100.0"/>
  </joint>
  <link name="rocker">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/rocker.stl"/>
      </geometry>
      <material name="rocker_material">
        <color rgba="0.6 0.6 0.6 1.0"/>
      </material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://assets/rocker.stl"/>
      </geometry>
    </collision>
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="0.009375" iyz="0" izz="0.009389999999999999"/>
    </inertial>
  </link>
  <link name="closing_pin_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-9"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>
  <joint name="closing_pin_1_frame" type="fixed">
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <parent link="coupler"/>
    <child link="closing_pin_1"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="closing_pin_1_z">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-9"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>
  <joint name="closing_pin_1_z_frame" type="fixed">
    <origin xyz="0.35 0.1 0" rpy="0 0 0"/>
    <parent link="coupler"/>
    <child link="closing_pin_1_z"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="closing_pin_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-9"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>
  <joint name="closing_pin_2_frame" type="fixed">
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <parent link="rocker"/>
    <child link="closing_pin_2"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="closing_pin_2_z">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-9"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>
    </inertial>
  </link>
  <joint name="closing_pin_2_z_frame" type="fixed">
    <origin xyz="0.25 0.1 0" rpy="0 0 0"/>
    <parent link="rocker"/>
    <child link="closing_pin_2_z"/>
    <axis xyz="0 0 0"/>
  </joint>
</robot>
