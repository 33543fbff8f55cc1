<!-- Target reaching object: a porcelain teapot (15 cm body, 24.3 cm from handle to spout tip,
     14.7 cm tall). Yaw is visible from above through the spout (+x), the handle (-x), the blue
     flower on one flank and the steam hole on the lid. The body `object` is a mocap body: its
     pose is set at run time (src/tasks/reach.rs); the frame is the centre of the foot on the
     table, +x towards the spout. -->
<mujoco model="teapot">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
      <default class="handle">
        <geom type="capsule" size="0.009" rgba="0.15 0.27 0.68 1"/>
      </default>
    </default>
  </default>
  <asset>
    <texture name="teapot_body" type="2d" file="reach_teapot_body.png"/>
    <material name="teapot_body" texture="teapot_body" specular="0.5" shininess="0.7"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="foot" type="cylinder" size="0.045 0.005" pos="0 0 0.005" rgba="0.94 0.94 0.96 1"/>
      <geom name="body" type="ellipsoid" size="0.075 0.075 0.058" pos="0 0 0.064" material="teapot_body"/>
      <geom name="lid" type="cylinder" size="0.038 0.006" pos="0 0 0.12" rgba="0.15 0.27 0.68 1"/>
      <geom name="knob" type="sphere" size="0.012" pos="0 0 0.135" rgba="0.95 0.75 0.2 1"/>
      <geom name="steam_hole" type="cylinder" size="0.005 0.0005" pos="0.026 0 0.1265" rgba="0.05 0.05 0.06 1"/>
      <geom name="spout" type="capsule" fromto="0.055 0 0.05 0.113 0 0.105" size="0.012" rgba="0.94 0.94 0.96 1"/>
      <geom name="handle_top" class="handle" fromto="-0.065 0 0.1 -0.103 0 0.095"/>
      <geom name="handle_side" class="handle" fromto="-0.103 0 0.095 -0.1 0 0.035"/>
      <geom name="handle_bottom" class="handle" fromto="-0.1 0 0.035 -0.065 0 0.035"/>
    </body>
  </worldbody>
</mujoco>
