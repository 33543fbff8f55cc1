<!-- The bare arm over the empty table: the foundation scene (IK, motion, rendering checks). -->
<mujoco model="arm">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <worldbody>
    <!-- A textured block so the wrist camera has something to look at. -->
    <body name="marker" pos="0.6 0 0">
      <geom type="box" size="0.05 0.03 0.02" pos="0 0 0.02" rgba="0.9 0.7 0.1 1" contype="2" conaffinity="2"/>
      <geom type="box" size="0.015 0.015 0.01" pos="0.035 0.0 0.05" rgba="0.1 0.3 0.8 1" contype="2" conaffinity="2"/>
    </body>
  </worldbody>
</mujoco>
