<!-- Target reaching object: a sneaker (23 x 8.4 cm, 8.6 cm tall at the heel tab). Yaw and heading are
     visible from above through the white toe cap (+x), the laces on the tongue, the dark collar
     opening and the red heel tab (-x), and the orange flashes on the flanks. The body `object` is
     a mocap body: its pose is set at run time (src/tasks/reach.rs); the frame is the centre of
     the sole on the table, +x towards the toe. -->
<mujoco model="shoe">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture name="shoe_upper" type="2d" file="reach_shoe_upper.png"/>
    <texture name="shoe_laces" type="2d" file="reach_shoe_laces.png"/>
    <material name="shoe_upper" texture="shoe_upper" specular="0.1"/>
    <material name="shoe_laces" texture="shoe_laces" specular="0.1"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="sole" type="box" size="0.115 0.042 0.009" pos="0 0 0.009" rgba="0.93 0.93 0.9 1"/>
      <geom name="upper" type="ellipsoid" size="0.1 0.039 0.045" pos="-0.01 0 0.018" material="shoe_upper"/>
      <geom name="toe" type="ellipsoid" size="0.036 0.038 0.022" pos="0.072 0 0.018" rgba="0.95 0.95 0.95 1"/>
      <geom name="tongue" type="box" size="0.034 0.017 0.003" pos="0.022 0 0.058" euler="0 0.32 0" material="shoe_laces"/>
      <geom name="collar" type="cylinder" size="0.031 0.028" pos="-0.05 0 0.052" rgba="0.11 0.17 0.43 1"/>
      <geom name="opening" type="cylinder" size="0.024 0.0005" pos="-0.05 0 0.0805" rgba="0.05 0.05 0.06 1"/>
      <geom name="heel_tab" type="box" size="0.007 0.014 0.02" pos="-0.084 0 0.066" rgba="0.85 0.1 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
