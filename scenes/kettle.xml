<!-- Target reaching object: an electric jug kettle (14.4 cm across its base, 20.3 cm from handle
     to spout, 16.2 cm tall). Yaw is visible from above through the handle (-x), the spout (+x), and
     the lid's silver hinge bar, red button and white arrow. The body `object` is a mocap body:
     its pose is set at run time (src/tasks/reach.rs); the frame is the centre of the power base
     on the table, +x towards the spout. -->
<mujoco model="kettle">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture name="kettle_side" type="2d" file="reach_kettle_side.png"/>
    <texture name="kettle_lid" type="2d" file="reach_kettle_lid.png"/>
    <material name="kettle_side" texture="kettle_side" specular="0.6" shininess="0.6"/>
    <material name="kettle_lid" texture="kettle_lid" specular="0.3" shininess="0.4"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="base" type="cylinder" size="0.072 0.008" pos="0 0 0.008" rgba="0.1 0.1 0.11 1"/>
      <geom name="body" type="cylinder" size="0.064 0.071" pos="0 0 0.087" material="kettle_side"/>
      <geom name="lid" type="cylinder" size="0.064 0.001" pos="0 0 0.159" material="kettle_lid"/>
      <geom name="spout" type="box" size="0.02 0.026 0.01" pos="0.07 0 0.146" euler="0 -0.35 0" rgba="0.12 0.12 0.13 1"/>
      <geom name="handle_grip" type="box" size="0.011 0.016 0.058" pos="-0.1 0 0.09" rgba="0.12 0.12 0.13 1"/>
      <geom name="handle_top" type="box" size="0.024 0.016 0.01" pos="-0.082 0 0.148" rgba="0.12 0.12 0.13 1"/>
      <geom name="handle_bottom" type="box" size="0.024 0.016 0.01" pos="-0.082 0 0.04" rgba="0.12 0.12 0.13 1"/>
    </body>
  </worldbody>
</mujoco>
