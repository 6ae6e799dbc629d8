<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820-class 7-DoF arm holding a table-tennis bat.
  Kinematics from KUKA's published figures: base to shoulder (A2) 360 mm, shoulder to elbow
  (A4) 420 mm, elbow to wrist (A6) 400 mm, wrist to flange 126 mm (reach 820 mm); axes
  z, y, z, y, z, y, z with intersecting shoulder, elbow and wrist axes.
  Joint ranges A1 +-170, A2 +-120, A3 +-170, A4 +-120, A5 +-170, A6 +-120, A7 +-175 deg;
  max joint speeds 85, 85, 100, 75, 130, 135, 135 deg/s; max torques 320, 320, 176, 176,
  110, 40, 40 N m; arm mass 29.9 kg.
  Per-link masses split the published total along the links; inertias are those of solid
  cylinders of the link's length (KUKA does not publish link inertias).
  The bat: a 152 mm blade (radius 76 mm, 12 mm thick, 0.17 kg) on a 100 mm handle held along
  the flange axis; its face normal is the flange's x axis. The bat frame's z axis is the face
  normal; its origin is the blade centre.
-->
<robot name="iiwa14_bat">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0800" rpy="0 0 0"/>
      <mass value="5.000"/>
      <inertia ixx="2.316667e-02" ixy="0" ixz="0" iyy="2.316667e-02" iyz="0" izz="2.500000e-02"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0800" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <mass value="4.000"/>
      <inertia ixx="1.973333e-02" ixy="0" ixz="0" iyy="1.973333e-02" iyz="0" izz="1.280000e-02"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.1050" rpy="0 0 0"/>
      <mass value="4.000"/>
      <inertia ixx="2.110000e-02" ixy="0" ixz="0" iyy="2.110000e-02" iyz="0" izz="1.280000e-02"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1050" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.21"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.1050" rpy="0 0 0"/>
      <mass value="3.500"/>
      <inertia ixx="1.715000e-02" ixy="0" ixz="0" iyy="1.715000e-02" iyz="0" izz="8.575000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1050" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.21"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <mass value="3.500"/>
      <inertia ixx="1.595417e-02" ixy="0" ixz="0" iyy="1.595417e-02" iyz="0" izz="8.575000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <mass value="3.400"/>
      <inertia ixx="1.439333e-02" ixy="0" ixz="0" iyy="1.439333e-02" iyz="0" izz="6.120000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1000" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.0400" rpy="0 0 0"/>
      <mass value="3.000"/>
      <inertia ixx="4.340250e-03" ixy="0" ixz="0" iyy="4.340250e-03" iyz="0" izz="5.400000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0400" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.081"/></geometry>
    </collision>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.0200" rpy="0 0 0"/>
      <mass value="3.500"/>
      <inertia ixx="2.778125e-03" ixy="0" ixz="0" iyy="2.778125e-03" iyz="0" izz="4.375000e-03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0200" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.045"/></geometry>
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
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.483530" effort="320"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.483530" effort="320"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.745329" effort="176"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.308997" effort="176"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="2.268928" effort="110"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="2.356194" effort="40"/>
  </joint>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054326" upper="3.054326" velocity="2.356194" effort="40"/>
  </joint>
  <!-- flange to blade centre: handle (100 mm) + blade radius (76 mm); the bat's z (face normal) is the flange's x -->
  <joint name="bat_mount" type="fixed">
    <parent link="link7"/>
    <child link="bat"/>
    <origin xyz="0 0 0.2210" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
