<!-- Target reaching object: a cereal box lying on its back (19 x 14 cm, 6.1 cm tall). Yaw and
     heading are visible from above through the printed front: a red banner with the brand's
     letters and a star badge along +y, a bowl of cereal rings at +x, -y and a green leaf at
     -x, -y. The body `object` is a mocap body: its pose is set at run time
     (src/tasks/reach.rs); the frame is the centre of the box's bottom on the table. -->
<mujoco model="cereal">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture name="cereal_front" type="2d" file="reach_cereal_front.png"/>
    <texture name="cereal_side" type="2d" file="reach_cereal_side.png"/>
    <material name="cereal_front" texture="cereal_front" specular="0.15"/>
    <material name="cereal_side" texture="cereal_side" specular="0.1"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="box" type="box" size="0.095 0.07 0.03" pos="0 0 0.03" material="cereal_side"/>
      <geom name="front" type="box" size="0.095 0.07 0.0005" pos="0 0 0.0605" material="cereal_front"/>
    </body>
  </worldbody>
</mujoco>
