<!-- Target reaching object: a coffee mug with a teaspoon (9.6 cm across and 10 cm tall; with
     the handle and the spoon 14.2 x 12.9 cm and 11.5 cm tall). Yaw is visible from above through
     the handle (+x), the latte-art heart pointing at the handle, and the spoon sticking out
     towards -y. The body `object` is a mocap body: its pose is set at run time
     (src/tasks/reach.rs); the frame is the centre of its base on the table, +x towards the
     handle. -->
<mujoco model="mug">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture name="mug_side" type="2d" file="reach_mug_side.png"/>
    <texture name="mug_top" type="2d" file="reach_mug_top.png"/>
    <material name="mug_side" texture="mug_side" specular="0.3" shininess="0.4"/>
    <material name="mug_top" texture="mug_top" specular="0.3" shininess="0.4"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="mug_body" type="cylinder" size="0.048 0.0495" pos="0 0 0.0495" material="mug_side"/>
      <geom name="mug_top" type="cylinder" size="0.048 0.0005" pos="0 0 0.0995" material="mug_top"/>
      <!-- Handle: a C of three capsules on the +x side. -->
      <geom name="handle_top" type="capsule" fromto="0.044 0 0.083 0.082 0 0.078" size="0.0105" rgba="0.78 0.12 0.14 1"/>
      <geom name="handle_side" type="capsule" fromto="0.082 0 0.078 0.08 0 0.03" size="0.0105" rgba="0.78 0.12 0.14 1"/>
      <geom name="handle_bottom" type="capsule" fromto="0.08 0 0.03 0.044 0 0.025" size="0.0105" rgba="0.78 0.12 0.14 1"/>
      <!-- A teaspoon leaning on the rim, its handle out over the -y side. -->
      <geom name="spoon" type="capsule" fromto="-0.012 0.0 0.09 -0.018 -0.068 0.108" size="0.0045" rgba="0.82 0.83 0.86 1"/>
      <geom name="spoon_end" type="ellipsoid" size="0.007 0.011 0.003" pos="-0.019 -0.07 0.109" euler="0.26 0 0" rgba="0.82 0.83 0.86 1"/>
    </body>
  </worldbody>
</mujoco>
