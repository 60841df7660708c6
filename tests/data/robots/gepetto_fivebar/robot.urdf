<?xml version="1.0" ?>
<!-- five-bar linkage, Gepetto example-parallel-robots style: loop cut at the distal
     joint, closed in 6D between the frame closedloop1_A and the massless link of the revolute
     joint closedloop1_B. Zero configuration open: the right chain points 135 degrees from +x
     (gap 0.47 m, 3 pi / 4). -->
<robot name="five_bar">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00333333" iyz="0" izz="0.00333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/base.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="mot1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="-0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="3e-05" ixy="0" ixz="0" iyy="0.0005625" iyz="0" izz="0.0005625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/link1.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="passive1" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="2.5e-05" ixy="0" ixz="0" iyy="0.000833333" iyz="0" izz="0.000833333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/link2.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="closedloop1_A_frame" type="fixed">
    <parent link="link2"/>
    <child link="closedloop1_A"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop1_A"/>
  <joint name="mot2" type="revolute">
    <parent link="base_link"/>
    <child link="link3"/>
    <origin xyz="0.1 0 0" rpy="0 0 2.356194490192345"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="3e-05" ixy="0" ixz="0" iyy="0.0005625" iyz="0" izz="0.0005625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/link1.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="passive2" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="2.5e-05" ixy="0" ixz="0" iyy="0.000833333" iyz="0" izz="0.000833333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="meshes/link2.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="closedloop1_B" type="revolute">
    <parent link="link4"/>
    <child link="closedloop1_B_link"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="10" velocity="10"/>
  </joint>
  <link name="closedloop1_B_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
