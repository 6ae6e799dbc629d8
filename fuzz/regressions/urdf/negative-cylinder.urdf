<?xml version="1.0"?>
<!--
  RM65-class 6-DoF arm holding a table-tennis bat.
  Kinematics from RealMan's published RM65-B figures: base height d1 = 240.5 mm,
  upper arm a2 = 256 mm, forearm d4 = 210 mm, wrist-to-flange d6 = 144 mm (reach 610 mm);
  joint ranges J1 +-178, J2 +-130, J3 +-135, J4 +-178, J5 +-128, J6 +-360 deg;
  max joint speeds 180 deg/s (J1-J2) aniyyd 225 deg/s (J3-J6); arm mass 7.2 kg.
  Per-link masses split the published total along the links; inertias are those of solid
  cylinders of the link's length (an approximation: RealMan does not publish link inertias).
  Effort limits are nominal rated torques of the joint modules' class (60/60/30/10/10/10 N m).
  The bat: a 152 mm blade (radius 76 mm, 12 mm thick with rubbers, 0.17 kg) on a 100 mm
  handle held along the flange axis, as a gripper holds it: the blade centre is 176 mm beyond
  the flange and the face normal is the flange's x axis, so the wrist swings the blade on a
  320 mm lever. The bat frame's z axis is the face normal; its origin is the blade centre.
-->
<robot name="rm65_bat">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0500" rpy="0 0 0"/>
      <mass value="1.000"/>
      <inertia ixx="1.458333e-03" ixy="0" ixz="0" iyy="1.458333e-03" iyz="0" izz="1.250000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0500" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.0600" rpy="0 0 0"/>
      <mass value="1.200"/>
      <inertia ixx="2.047500e-03" ixy="0" ixz="0" iyy="2.047500e-03" iyz="0" izz="1.215000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0600" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.1280" rpy="0 0 0"/>
      <mass value="1.600"/>
      <inertia ixx="9.548133e-03" ixy="0" ixz="0" iyy="9.548133e-03" iyz="0" izz="1.620000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1280" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.256"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.0500" rpy="0 0 0"/>
      <mass value="1.000"/>
      <inertia ixx="1.233333e-03" ixy="0" ixz="0" iyy="1.233333e-03" iyz="0" izz="8.000000e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0500" rpy="0 0 0"/>
      <geometry><cylinder radius="-.04" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.1050" rpy="0 0 0"/>
      <mass value="0.900"/>
      <inertia ixx="3.632400e-03" ixy="0" ixz="0" iyy="3.632400e-03" iyz="0" izz="6.498000e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1050" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.21"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.0400" rpy="0 0 0"/>
      <mass value="0.800"/>
      <inertia ixx="6.716667e-04" ixy="0" ixz="0" iyy="6.716667e-04" iyz="0" izz="4.900000e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0400" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.0720" rpy="0 0 0"/>
      <mass value="0.700"/>
      <inertia ixx="1.423975e-03" ixy="0" ixz="0" iyy="1.423975e-03" iyz="0" izz="4.287500e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0720" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.144"/></geometry>
    </collision>
  </link>
  <link name="bat">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="2.475200e-04" ixy="0" ixz="0" iyy="2.475200e-04" iyz="0" izz="4.909600e-04"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.076" length="0.012"/></geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.2405" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.106686" upper="3.106686" velocity="3.141593" effort="60"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.268928" upper="2.268928" velocity="3.141593" effort="60"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.256" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.356194" upper="2.356194" velocity="3.926991" effort="30"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.106686" upper="3.106686" velocity="3.926991" effort="10"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.234021" upper="2.234021" velocity="3.926991" effort="10"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" velocity="3.926991" effort="10"/>
  </joint>
  <!-- wrist centre to blade centre: d6 (144 mm) + handle (100 mm) + blade radius (76 mm);
       the bat's z (face normal) is the flange's x -->
  <joint name="bat_mount" type="fixed">
    <parent link="link6"/>
    <child link="bat"/>
    <origin xyz="0 0 0.320" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
