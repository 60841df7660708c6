<robot name="crank_slider">
<!-- Link part_1 -->
<link name="part_1">
<visual>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/part_1.stl"/>
</geometry>
<material name="part_1_material">
<color rgba="0.2 0.2 0.2 1.0"/>
</material>
</visual>
<collision>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/part_1.stl"/>
</geometry>
</collision>
<inertial>
<origin xyz="0.080000000000000002 0 0.050000000000000003" rpy="0 0 0"/>
<mass value="0.47999999999999998" />
<inertia ixx="0.00040999999999999999" ixy="0" ixz="0" iyy="0.0012999999999999999" iyz="0" izz="0.0011000000000000001" />
</inertial>
</link>

<!-- Joint from part_1 to part_2 -->
<joint name="dof_crank" type="revolute">
<origin xyz="0 0 0.10000000000000001" rpy="1.5707963267948966 -0 0" />
<parent link="part_1" />
<child link="part_2" />
<axis xyz="0 0 1"/>
<limit effort="10" velocity="20" lower="-3.14159" upper="3.14159" />
<joint_properties friction="0.0"/>
</joint>

<!-- Link part_2 -->
<link name="part_2">
<visual>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/part_2.stl"/>
</geometry>
<material name="part_2_material">
<color rgba="0.615686 0.811765 0.929412 1.0"/>
</material>
</visual>
<collision>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/part_2.stl"/>
</geometry>
</collision>
<inertial>
<origin xyz="0.012500000000000004 0.021650635094610973 1.3257190484061343e-18" rpy="0 0 0"/>
<mass value="0.021000000000000001" />
<inertia ixx="4.1724999999999994e-06" ixy="-2.2992974470476849e-06" ixz="-1.4079136294073141e-22" iyy="1.5175000000000005e-06" iyz="-2.3773455988447988e-22" izz="5.4e-06" />
</inertial>
</link>

<!-- Joint from part_2 to part_2_2 -->
<joint name="dof_rod" type="revolute">
<origin xyz="0.025000000000000008 0.043301270189221946 2.6514380968122685e-18" rpy="0 -0 0" />
<parent link="part_2" />
<child link="part_2_2" />
<axis xyz="0 0 1"/>
<limit effort="10" velocity="20" lower="-3.14159" upper="3.14159" />
<joint_properties friction="0.0"/>
</joint>

<!-- Link part_2_2 -->
<link name="part_2_2">
<visual>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/part_2_2.stl"/>
</geometry>
<material name="part_2_2_material">
<color rgba="0.615686 0.811765 0.929412 1.0"/>
</material>
</visual>
<collision>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/part_2_2.stl"/>
</geometry>
</collision>
<inertial>
<origin xyz="0.071807033081725355 -0.021650635094610973 -1.3257190484061343e-18" rpy="0 0 0"/>
<mass value="0.042999999999999997" />
<inertia ixx="7.1633333333333407e-06" ixy="2.2564103990384581e-05" ixz="1.3816528863726251e-21" iyy="7.5196666666666671e-05" iyz="-4.1658401950995757e-22" izz="8.2000000000000001e-05" />
</inertial>
</link>

<!-- Joint from part_1 to slider_1 -->
<joint name="dof_slider" type="prismatic">
<origin xyz="0.10000000000000001 0 0.10000000000000001" rpy="0 1.5707963267948966 0" />
<parent link="part_1" />
<child link="slider_1" />
<axis xyz="0 0 1"/>
<limit effort="10" velocity="20" lower="-0.05" upper="0.12" />
<joint_properties friction="0.0"/>
</joint>

<!-- Link slider_1 -->
<link name="slider_1">
<visual>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/slider_1.stl"/>
</geometry>
<material name="slider_1_material">
<color rgba="0.615686 0.811765 0.929412 1.0"/>
</material>
</visual>
<collision>
<origin xyz="0 0 0" rpy="0 0 0" />
<geometry>
<mesh filename="package://crank_slider/meshes/slider_1.stl"/>
</geometry>
</collision>
<inertial>
<origin xyz="1.3877787807814457e-17 0 0.068614066163450699" rpy="0 0 0"/>
<mass value="0.096000000000000002" />
<inertia ixx="6.3999999999999997e-06" ixy="0" ixz="-4.334522294642863e-39" iyy="6.3999999999999997e-06" iyz="0" izz="6.3999999999999997e-06" />
</inertial>
</link>

<!-- Frame closing_pin_1 (dummy link + fixed joint) -->
<link name="closing_pin_1">
<origin xyz="0 0 0" rpy="0 0 0" />
<inertial>
<origin xyz="0 0 0" rpy="0 0 0" />
<mass value="1e-9" />
<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
</inertial>
</link>
<joint name="closing_pin_1_frame" type="fixed">
<origin xyz="0.14361406616345068 -0.043301270189221946 -2.6514380968122685e-18" rpy="0 -0 0" />
<parent link="part_2_2" />
<child link="closing_pin_1" />
<axis xyz="0 0 0"/>
</joint>

<!-- Frame closing_pin_1_z (dummy link + fixed joint) -->
<link name="closing_pin_1_z">
<origin xyz="0 0 0" rpy="0 0 0" />
<inertial>
<origin xyz="0 0 0" rpy="0 0 0" />
<mass value="1e-9" />
<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
</inertial>
</link>
<joint name="closing_pin_1_z_frame" type="fixed">
<origin xyz="0.14361406616345068 -0.043301270189221946 0.099999999999999992" rpy="0 -0 0" />
<parent link="part_2_2" />
<child link="closing_pin_1_z" />
<axis xyz="0 0 0"/>
</joint>

<!-- Frame closing_pin_2 (dummy link + fixed joint) -->
<link name="closing_pin_2">
<origin xyz="0 0 0" rpy="0 0 0" />
<inertial>
<origin xyz="0 0 0" rpy="0 0 0" />
<mass value="1e-9" />
<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
</inertial>
</link>
<joint name="closing_pin_2_frame" type="fixed">
<origin xyz="1.3877787807814457e-17 0 0.068614066163450699" rpy="1.5707963267948966 -1.5707963267948966 0" />
<parent link="slider_1" />
<child link="closing_pin_2" />
<axis xyz="0 0 0"/>
</joint>

<!-- Frame closing_pin_2_z (dummy link + fixed joint) -->
<link name="closing_pin_2_z">
<origin xyz="0 0 0" rpy="0 0 0" />
<inertial>
<origin xyz="0 0 0" rpy="0 0 0" />
<mass value="1e-9" />
<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
</inertial>
</link>
<joint name="closing_pin_2_z_frame" type="fixed">
<origin xyz="1.3877787807814457e-17 -0.10000000000000001 0.068614066163450699" rpy="1.5707963267948966 -1.5707963267948966 0" />
<parent link="slider_1" />
<child link="closing_pin_2_z" />
<axis xyz="0 0 0"/>
</joint>

</robot>
