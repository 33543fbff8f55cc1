<!-- Task `scoop` (src/tasks/scoop.rs): the gripper holds a scoop and scoops up a small bag
     lying on the table: the demo starts with the scoop pitched 12 deg (leading edge down; R is
     that tilt), lowers the edge to 1.5 mm above the table beside the bag, thrusts it under the
     bag, tips the scoop back and lifts.
     Bag: a rigid bean bag of six 11 mm spheres (58 x 40 x 22 mm, 40 g), a loose free body placed
     relative to the task frame at reset. A low wooden backstop lies 3 mm beyond it. Scoop: 2 mm
     blade, 110 x 60 mm, 22 mm walls on three sides. Friction: bag-scoop 0.4, bag-table 0.8.
     Success: the bag touching the scoop with its centre >= 50 mm above the table.
     Frames: `fixture` (mocap) = task frame on the table (the backstop and a mat under the bag);
     the `tool` frame is the scoop's grasp frame on the handle (= the tcp while held; z points
     down, x along the blade toward its leading edge). -->
<mujoco model="scoop">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="tool">
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="0.4 0.005 0.0001"
            solref="0.004 1" rgba="0.2 0.6 0.75 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0">
      <!-- Demo waypoints (tcp frames; the blade's leading edge is 90 mm ahead of and 76 mm below
           the tcp): `start`: pitched 12 deg, 100 mm above the table with the tcp 98 mm beyond the bag
           (so that the wrist camera sees the bag past the blade); `behind`: edge 50 mm behind
           the bag's centre and 40 mm up;
           `down`: edge 1.5 mm above the table; `thrust`: edge 76 mm further, under the bag's far
           side; `tilt`: pitched back to -8 deg (edge up), edge 15 mm up; `lift`: 100 mm higher. -->
      <site name="start" class="wp" pos="0.09777 0 0.19305" quat="0 0.994522 0 -0.104528"/>
      <site name="behind" class="wp" pos="-0.12223 0 0.13305" quat="0 0.994522 0 -0.104528"/>
      <site name="down" class="wp" pos="-0.12223 0 0.09455" quat="0 0.994522 0 -0.104528"/>
      <site name="thrust" class="wp" pos="-0.04623 0 0.09455" quat="0 0.994522 0 -0.104528"/>
      <site name="tilt" class="wp" pos="-0.07370 0 0.07773" quat="0 0.997564 0 0.069756"/>
      <site name="lift" class="wp" pos="-0.07370 0 0.17773" quat="0 0.997564 0 0.069756"/>
      <camera name="closeup" pos="0.25 -0.3 0.25" xyaxes="0.7682 0.6402 0 -0.3142 0.3771 0.8713" fovy="45"/>
      <!-- Backstop: a wooden block just beyond the bag (3 mm gap), as one scoops against the
           side of a tray. -->
      <geom name="backstop" type="box" size="0.015 0.07 0.0125" pos="0.047 0 0.0125" contype="4" conaffinity="1"
            condim="3" friction="0.6 0.005 0.0001" solref="0.004 1" rgba="0.62 0.45 0.28 1"/>
      <geom name="mat" type="box" size="0.07 0.05 0.0005" pos="0 0 0.0003" rgba="0.3 0.45 0.3 1" contype="0" conaffinity="0"/>
    </body>

    <!-- The bag: a loose part, placed relative to the task frame at reset. -->
    <body name="bag" pos="0.6 0 0.011">
      <freejoint name="bag_free"/>
      <geom type="sphere" size="0.011" pos="-0.018 -0.009 0" mass="0.0067" friction="0.4 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <geom type="sphere" size="0.011" pos="0 -0.009 0" mass="0.0067" friction="0.4 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <geom type="sphere" size="0.011" pos="0.018 -0.009 0" mass="0.0067" friction="0.4 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <geom type="sphere" size="0.011" pos="-0.018 0.009 0" mass="0.0067" friction="0.4 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <geom type="sphere" size="0.011" pos="0 0.009 0" mass="0.0067" friction="0.4 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <geom type="sphere" size="0.011" pos="0.018 0.009 0" mass="0.0067" friction="0.4 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <geom type="box" size="0.02 0.012 0.009" rgba="0.85 0.45 0.15 1" contype="0" conaffinity="0" mass="0"/>
      <site name="bag_center" pos="0 0 0" size="0.002" group="4"/>
    </body>

    <!-- The scoop, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.69777 0 0.19305" quat="0 0.994522 0 -0.104528">
      <freejoint name="tool_free"/>
      <geom name="handle" class="tool" size="0.006 0.006 0.052" pos="0 0 0.022" rgba="0.15 0.15 0.17 1" mass="0.02"/>
      <geom name="blade" class="tool" size="0.055 0.03 0.001" pos="0.035 0 0.075" mass="0.03"/>
      <geom name="wall_l" class="tool" size="0.04 0.001 0.011" pos="0.02 0.029 0.064" mass="0.004"/>
      <geom name="wall_r" class="tool" size="0.04 0.001 0.011" pos="0.02 -0.029 0.064" mass="0.004"/>
      <geom name="wall_back" class="tool" size="0.001 0.03 0.011" pos="-0.019 0 0.064" mass="0.004"/>
      <site name="edge" pos="0.09 0 0.076" size="0.002" group="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- The grasp: the tool frame held at the tcp (tcp in the hand frame: 9.4 cm along z,
         turned -90 deg about z). Switched on at reset. -->
    <weld name="grasp" body1="hand" body2="tool" relpose="0 0 0.094 0.70710678 0 0 -0.70710678"
          active="false" solref="0.004 1"/>
  </equality>
  <contact>
    <exclude body1="hand" body2="tool"/>
    <exclude body1="finger_l" body2="tool"/>
    <exclude body1="finger_r" body2="tool"/>
  </contact>
</mujoco>
