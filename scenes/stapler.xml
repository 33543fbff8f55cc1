<!-- Target reaching object: a desk stapler (17 x 5.2 cm, 4.6 cm tall). Yaw and heading are
     visible from above through the red top arm with a black grip at the nose (+x), a white logo
     stripe and a silver end cap, and the black hinge block with its silver pin at the back (-x).
     The body `object` is a mocap body: its pose is set at run time (src/tasks/reach.rs); the
     frame is the centre of the base on the table, +x towards the nose. -->
<mujoco model="stapler">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture name="stapler_top" type="2d" file="reach_stapler_top.png"/>
    <material name="stapler_top" texture="stapler_top" specular="0.4" shininess="0.5"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="base" type="box" size="0.085 0.026 0.005" pos="0 0 0.005" rgba="0.14 0.14 0.15 1"/>
      <geom name="anvil" type="box" size="0.012 0.012 0.0008" pos="0.068 0 0.0106" rgba="0.8 0.8 0.83 1"/>
      <geom name="hinge" type="box" size="0.014 0.02 0.014" pos="-0.07 0 0.019" rgba="0.14 0.14 0.15 1"/>
      <geom name="pin" type="cylinder" size="0.006 0.022" pos="-0.072 0 0.03" euler="1.5707963 0 0" rgba="0.8 0.8 0.83 1"/>
      <geom name="magazine" type="box" size="0.07 0.011 0.007" pos="-0.004 0 0.022" rgba="0.6 0.6 0.63 1"/>
      <geom name="arm" type="box" size="0.082 0.02 0.007" pos="0.0 0 0.037" euler="0 0.03 0" material="stapler_top"/>
      <geom name="nose" type="box" size="0.007 0.019 0.011" pos="0.077 0 0.027" rgba="0.14 0.14 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
