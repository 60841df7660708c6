<?xml version="1.0" ?>
<!-- Delta-like robot, Gepetto style: three legs motor - arm - rod; the rods' upper joints
     are replaced by SPHERICAL in robot.yaml, their lower ends close in 3D on the platform
     (a ball joint): each rod spins freely between two ball joints. The platform translates
     on a massless XYZ prismatic chain (it stands for the parallelograms). Closed at zero. -->
<robot name="delta_like">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.04"/>
    </inertial>
  </link>
  <joint name="mot1" type="revolute">
    <parent link="base_link"/>
    <child link="arm1"/>
    <origin xyz="0.2 0.0 0" rpy="0 0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="10"/>
  </joint>
  <link name="arm1">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00104167"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://delta_description/meshes/arm.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="spherical1" type="revolute">
    <parent link="arm1"/>
    <child link="rod1"/>
    <origin xyz="0.25 0 0" rpy="0 2.498091544796509 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="rod1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-06" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00104167"/>
    </inertial>
  </link>
  <joint name="closedloop1_A_frame" type="fixed">
    <parent link="rod1"/>
    <child link="closedloop1_A"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop1_A"/>
  <joint name="mot2" type="revolute">
    <parent link="base_link"/>
    <child link="arm2"/>
    <origin xyz="-0.09999999999999996 0.17320508075688776 0" rpy="0 0 2.0943951023931953"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="10"/>
  </joint>
  <link name="arm2">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00104167"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://delta_description/meshes/arm.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="spherical2" type="revolute">
    <parent link="arm2"/>
    <child link="rod2"/>
    <origin xyz="0.25 0 0" rpy="0 2.498091544796509 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="rod2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-06" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00104167"/>
    </inertial>
  </link>
  <joint name="closedloop2_A_frame" type="fixed">
    <parent link="rod2"/>
    <child link="closedloop2_A"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop2_A"/>
  <joint name="mot3" type="revolute">
    <parent link="base_link"/>
    <child link="arm3"/>
    <origin xyz="-0.10000000000000009 -0.17320508075688767 0" rpy="0 0 4.1887902047863905"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="10"/>
  </joint>
  <link name="arm3">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00104167"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <mesh filename="package://delta_description/meshes/arm.stl"/>
      </geometry>
    </visual>
  </link>
  <joint name="spherical3" type="revolute">
    <parent link="arm3"/>
    <child link="rod3"/>
    <origin xyz="0.25 0 0" rpy="0 2.498091544796509 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
  <link name="rod3">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="5e-06" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00104167"/>
    </inertial>
  </link>
  <joint name="closedloop3_A_frame" type="fixed">
    <parent link="rod3"/>
    <child link="closedloop3_A"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop3_A"/>
  <joint name="platform_x" type="prismatic">
    <parent link="base_link"/>
    <child link="platform_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
  </joint>
  <link name="platform_x_link"/>
  <joint name="platform_y" type="prismatic">
    <parent link="platform_x_link"/>
    <child link="platform_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
  </joint>
  <link name="platform_y_link"/>
  <joint name="platform_z" type="prismatic">
    <parent link="platform_y_link"/>
    <child link="platform"/>
    <origin xyz="0 0 -0.29999999999999993" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
  </joint>
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="closedloop1_B_frame" type="fixed">
    <parent link="platform"/>
    <child link="closedloop1_B"/>
    <origin xyz="0.05 0.0 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop1_B"/>
  <joint name="closedloop2_B_frame" type="fixed">
    <parent link="platform"/>
    <child link="closedloop2_B"/>
    <origin xyz="-0.02499999999999999 0.04330127018922194 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop2_B"/>
  <joint name="closedloop3_B_frame" type="fixed">
    <parent link="platform"/>
    <child link="closedloop3_B"/>
    <origin xyz="-0.025000000000000022 -0.04330127018922192 0" rpy="0 0 0"/>
  </joint>
  <link name="closedloop3_B"/>
</robot>
