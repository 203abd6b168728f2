<?xml version="1.0"?>
<!-- A three-joint arm with a one-slide gripper: the URDF twin of arm3.xml (tests). -->
<robot name="arm3">
  <link name="base"/>
  <joint name="a1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="40" velocity="3"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0.01 0.2"/><mass value="2.0"/>
      <inertia ixx="0.05" ixy="0.001" ixz="0" iyy="0.045" iyz="0.002" izz="0.01"/></inertial>
  </link>
  <joint name="a2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.4" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="30" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0.02"/><mass value="1.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0.0005" iyy="0.03" iyz="0" izz="0.03"/></inertial>
  </link>
  <joint name="a3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.2"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="4"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.05 0.01 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="f1" type="prismatic">
    <parent link="link3"/><child link="finger"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <link name="finger">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
</robot>
