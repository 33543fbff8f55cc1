<!-- Task `bottle` (src/tasks/bottle.rs): the gripper holds a lid (cap) and places it onto a
     bottle's neck, then lets go.
     Tolerances: neck radius 12 mm; cap bore 14.5 mm (12-sided, flat-to-flat radius), so 2.5 mm
     radial clearance; cap 20 mm tall, 17 mm deep bore. Success: the cap's centre within 3 mm
     (horizontally) of the neck axis and within 2 mm of its seated height, after release.
     Frames: `fixture` (mocap) = task frame on the table; the `tool` frame is the cap's centre
     and grasp frame (= the tcp while held; z points down, out of the cap's open end). -->
<mujoco model="bottle">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <geom type="cylinder" contype="4" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"
            solref="0.004 1" rgba="0.2 0.55 0.35 0.95"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="tool">
      <geom contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001" solref="0.004 1"
            rgba="0.85 0.15 0.1 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0" childclass="fixture">
      <!-- Demo waypoints (tcp = cap centre): cap rim 10 mm above the neck top; cap 2.5 mm above
           its seat, where the gripper lets go. -->
      <site name="start" class="wp" pos="0 0 0.215" euler="3.14159265 0 0"/>
      <site name="place" class="wp" pos="0 0 0.1905" euler="3.14159265 0 0"/>
      <camera name="closeup" pos="0.28 -0.28 0.32" xyaxes="0.7071 0.7071 0 -0.2926 0.2926 0.9104" fovy="40"/>
      <geom name="body" size="0.035 0.07" pos="0 0 0.07" mass="0.4"/>
      <geom name="shoulder" size="0.022 0.0125" pos="0 0 0.1525" mass="0.05"/>
      <geom name="neck" size="0.012 0.015" pos="0 0 0.18" mass="0.02"/>
      <geom name="label" size="0.0355 0.03" pos="0 0 0.07" rgba="0.95 0.9 0.75 1" contype="0" conaffinity="0"/>
      <!-- Success region: the cap centre seated on the neck (neck top 0.195 - bore depth 0.007). -->
      <site name="cap_seated" class="fixture" pos="0 0 0.188" size="0.003 0.003 0.002"/>
    </body>

    <!-- The cap, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.6 0 0.215" euler="3.14159265 0 0">
      <freejoint name="tool_free"/>
      <geom name="cap_top" class="tool" type="cylinder" size="0.0175 0.0015" pos="0 0 -0.0085" mass="0.003"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="0.016000 0.000000 0.0015" euler="0 0 0.000000" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="0.013856 0.008000 0.0015" euler="0 0 0.523599" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="0.008000 0.013856 0.0015" euler="0 0 1.047198" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="0.000000 0.016000 0.0015" euler="0 0 1.570796" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="-0.008000 0.013856 0.0015" euler="0 0 2.094395" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="-0.013856 0.008000 0.0015" euler="0 0 2.617994" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="-0.016000 0.000000 0.0015" euler="0 0 3.141593" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="-0.013856 -0.008000 0.0015" euler="0 0 3.665191" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="-0.008000 -0.013856 0.0015" euler="0 0 4.188790" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="-0.000000 -0.016000 0.0015" euler="0 0 4.712389" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="0.008000 -0.013856 0.0015" euler="0 0 5.235988" mass="0.0015"/>
      <geom class="tool" type="box" size="0.0015 0.0047 0.0085" pos="0.013856 -0.008000 0.0015" euler="0 0 5.759587" mass="0.0015"/>
      <site name="cap_center" pos="0 0 0" size="0.002" group="4"/>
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
