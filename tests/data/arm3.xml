<!-- arm3.urdf written as an MJCF by hand (tests): joints prefixed robot0_, a position
     servo, a geared motor, an actuatorfrcrange, a gripper servo, gravity compensation
     and armature, as a hand-written robot model has them. -->
<mujoco model="arm3">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.002"/>
  <default>
    <joint damping="0.1" frictionloss="0.05" armature="0.02"/>
  </default>
  <worldbody>
    <body name="base">
      <geom type="box" size="0.1 0.1 0.05" mass="3"/>
      <body name="link1" pos="0 0 0.1">
        <joint name="robot0_a1" axis="0 0 1" range="-3 3"/>
        <inertial pos="0 0.01 0.2" mass="2.0" fullinertia="0.05 0.045 0.01 0.001 0 0.002"/>
        <geom type="mesh" mesh="missing_link1"/>
        <body name="link2" pos="0 0 0.4" euler="0.3 0 0">
          <joint name="robot0_a2" axis="0 1 0" range="-2 2"/>
          <inertial pos="0.2 0 0.02" mass="1.5" fullinertia="0.004 0.03 0.03 0 0.0005 0"/>
          <body name="link3" pos="0.4 0 0" euler="0 0 0.2" gravcomp="1">
            <joint name="robot0_a3" axis="1 0 0" range="-2 2" actuatorfrcrange="-3 3"/>
            <inertial pos="0.05 0.01 0" mass="0.5" diaginertia="0.001 0.002 0.002"/>
            <site name="tool" pos="0.1 0 0"/>
            <body name="finger" pos="0.1 0 0">
              <joint name="robot0_f1" type="slide" axis="0 1 0" range="0 0.04"/>
              <inertial pos="0.02 0 0" mass="0.2" diaginertia="0.0001 0.0001 0.0001"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <asset>
    <mesh name="missing_link1" file="no_such_mesh.stl"/>
  </asset>
  <actuator>
    <position name="servo1" joint="robot0_a1" kp="500" kv="50"/>
    <motor name="motor2" joint="robot0_a2" gear="2" ctrlrange="-5 5"/>
    <position name="servo3" joint="robot0_a3" kp="100" forcerange="-8 8"/>
    <position name="gripper" joint="robot0_f1" kp="200" ctrlrange="0 0.04"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.5 -0.5 0.02" ctrl="0 0 -0.5 0.02"/>
  </keyframe>
  <sensor>
    <jointpos joint="robot0_f1"/>
  </sensor>
</mujoco>
