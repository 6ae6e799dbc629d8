<robot name="branch">
  <link name="base_link"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="bat"><inertial><mass value="0.17"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <collision><geometry><cylinder radius="0.076" length="0.012"/></geometry></collision></link>
  <link name="side"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="bat"/><origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
  <joint name="j2" type="revolute"><parent link="base_link"/><child link="side"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
</robot>
