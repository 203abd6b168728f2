<?xml version="1.0"?>
<!-- A heavy upper arm on a weak shoulder, a light forearm: with the shoulder limited to
     1 N·m, gravity (up to 4.9 N·m) exceeds the limit on most of a circle about (1.5, 1.0).
     Before the forward floor of the time-scaling step, the reference ran backwards along
     the path and c ran off to -1e32 within 0.1 s (tests/test_runaway.py). -->
<robot name="weak_shoulder">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0 0 -0.25"/><mass value="2.0"/>
      <inertia ixx="0.01" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0 0 -0.15"/><mass value="0.05"/>
      <inertia ixx="0.0001" iyy="0.0004" izz="0.0004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="5" velocity="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0 0 -0.5"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="5" velocity="10"/>
  </joint>
</robot>
