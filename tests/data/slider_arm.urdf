<?xml version="1.0"?>
<!-- A vertical slider carrying a pendulum: joint "lift" is prismatic (m, m/s, N), joint
     "swing" revolute (rad, rad/s, N·m). For the unit labels of tests/test_new_user.py. -->
<robot name="slider_arm">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="pendulum">
    <inertial><origin xyz="0 0 -0.2"/><mass value="0.5"/>
      <inertia ixx="0.002" iyy="0.002" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="carriage"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="40" velocity="2"/>
  </joint>
  <joint name="swing" type="revolute">
    <parent link="carriage"/><child link="pendulum"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="5" velocity="10"/>
  </joint>
</robot>
