<!-- Task `knife` (src/tasks/knife.rs): the gripper holds a wooden knife and inserts it into the
     middle slot of a knife rack, then lets go. The rack is one uniform colour, as in the paper
     (its slots barely show in an image: that is what made the task hard there).
     Tolerances: blade 2 mm thick, 20 mm wide, 100 mm long; slots 5 mm wide, 30 mm long, 80 mm
     deep (1.5 mm clearance per side across, 5 mm per end along). Success: the blade tip >= 50 mm
     deep inside the middle slot after release.
     Frames: `fixture` (mocap) = task frame on the table; the `tool` frame is the knife's grasp
     frame on the handle (= the tcp while held; z points down, toward the tip). -->
<mujoco model="knife">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <geom type="box" contype="4" conaffinity="1" condim="3" friction="0.5 0.005 0.0001"
            solref="0.004 1" rgba="0.55 0.36 0.2 1"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="tool">
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="0.5 0.005 0.0001"
            solref="0.004 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0" childclass="fixture">
      <!-- Demo waypoints (tcp frames): blade tip 10 mm above the rack top; tip 75 mm deep
           (5 mm above the slot bottom), where the gripper lets go. -->
      <site name="start" class="wp" pos="0 0 0.255" euler="3.14159265 0 0"/>
      <site name="insert" class="wp" pos="0 0 0.17" euler="3.14159265 0 0"/>
      <camera name="closeup" pos="0.22 -0.22 0.25" xyaxes="0.7071 0.7071 0 -0.3541 0.3541 0.8656" fovy="45"/>
      <!-- Rack: 100 x 70 x 100 mm; three 5 x 30 mm slots at x = -25, 0, +25 mm, 80 mm deep. -->
      <geom name="rack_base" size="0.05 0.035 0.01" pos="0 0 0.01"/>
      <geom size="0.01125 0.035 0.04" pos="-0.03875 0 0.06"/>
      <geom size="0.01 0.035 0.04" pos="-0.0125 0 0.06"/>
      <geom size="0.01 0.035 0.04" pos="0.0125 0 0.06"/>
      <geom size="0.01125 0.035 0.04" pos="0.03875 0 0.06"/>
      <geom size="0.0025 0.01 0.04" pos="-0.025 -0.025 0.06"/>
      <geom size="0.0025 0.01 0.04" pos="-0.025 0.025 0.06"/>
      <geom size="0.0025 0.01 0.04" pos="0 -0.025 0.06"/>
      <geom size="0.0025 0.01 0.04" pos="0 0.025 0.06"/>
      <geom size="0.0025 0.01 0.04" pos="0.025 -0.025 0.06"/>
      <geom size="0.0025 0.01 0.04" pos="0.025 0.025 0.06"/>
      <!-- Success region: the middle slot from (2 mm below) its bottom up to 50 mm below the rack top. -->
      <site name="slot_deep" pos="0 0 0.034" size="0.0025 0.015 0.016"/>
    </body>

    <!-- The knife, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.6 0 0.255" euler="3.14159265 0 0">
      <freejoint name="tool_free"/>
      <geom name="handle" class="tool" size="0.008 0.012 0.045" rgba="0.75 0.58 0.38 1" mass="0.03"/>
      <geom name="blade" class="tool" size="0.001 0.01 0.05" pos="0 0 0.095" rgba="0.82 0.68 0.48 1" mass="0.015"/>
      <site name="tip" pos="0 0 0.145" size="0.001" group="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- The grasp: the tool frame held at the tcp (tcp in the hand frame: 9.4 cm along z,
         turned -90 deg about z). Switched on at reset, off when the gripper opens. -->
    <weld name="grasp" body1="hand" body2="tool" relpose="0 0 0.094 0.70710678 0 0 -0.70710678"
          active="false" solref="0.004 1"/>
  </equality>
  <contact>
    <exclude body1="hand" body2="tool"/>
    <exclude body1="finger_l" body2="tool"/>
    <exclude body1="finger_r" body2="tool"/>
  </contact>
</mujoco>
