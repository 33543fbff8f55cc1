<!-- Task `hammer` (src/tasks/hammer.rs): the gripper holds a hammer and knocks a nail into a
     hole in a wooden block with one strike.
     The nail slides down its hole on a slide joint with dry friction 30 N (frictionloss, made
     stiff with solreffriction/solimpfriction so that it does not creep under a load below 30 N)
     and light damping. A slow push along the same path does not beat it: the strike's commanded
     path goes only 10 mm past the nail head, so the arm's quasi-static push is small and the
     strike's momentum drives the nail home (strike 13-17 mm, quarter-speed push 7-9 mm).
     Hammer: 0.8 kg head (24 x 24 mm face) 100 mm from the grip. Nail: 16 x 16 mm head standing
     20 mm proud. Success: nail driven >= 10 mm.
     Frames: `fixture` (mocap) = task frame on the table, at the nail; the `tool` frame is the
     hammer's grasp frame on the handle (= the tcp while held; z points down; the handle runs
     from it toward (-sin 35, cos 35, 0) in the tool frame, to the head). -->
<mujoco model="hammer">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <geom type="box" contype="4" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"
            solref="0.004 1" rgba="0.72 0.55 0.32 1"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="tool">
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001" solref="0.004 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0" childclass="fixture">
      <!-- Demo waypoints (tcp frames; the hammer face is 100 mm from the tcp along the handle and
           30 mm below it; the handle is held turned 35 deg in the hand, so that the wrist camera
           sees the block beside it): `start`: the hammer raised, face 106 mm above the nail head;
           `strike`: the face 10 mm below the nail head's starting height; `above` = start. -->
      <site name="start" class="wp" pos="0.05736 0.08192 0.2" euler="3.14159265 0 0"/>
      <site name="strike" class="wp" pos="0.05736 0.08192 0.084" euler="3.14159265 0 0"/>
      <site name="above" class="wp" pos="0.05736 0.08192 0.2" euler="3.14159265 0 0"/>
      <camera name="closeup" pos="0.25 -0.3 0.22" xyaxes="0.8137 0.5812 0 -0.2136 0.2991 0.93" fovy="45"/>
      <geom name="block" size="0.04 0.03 0.02" pos="0 0 0.02"/>
      <geom name="hole" type="cylinder" size="0.005 0.0002" pos="0 0 0.0401" rgba="0.15 0.1 0.05 1" contype="0" conaffinity="0"/>
      <body name="nail" pos="0 0 0.04">
        <joint name="nail" type="slide" axis="0 0 -1" range="0 0.02" frictionloss="30" damping="5" armature="0" solreffriction="0.002 1" solimpfriction="0.9999 0.9999 0.001"/>
        <geom name="nail_head" size="0.008 0.008 0.002" pos="0 0 0.022" rgba="0.6 0.6 0.65 1" mass="0.006"/>
        <geom name="nail_shank" size="0.0025 0.0025 0.02" pos="0 0 0" rgba="0.6 0.6 0.65 1" mass="0.004"/>
      </body>
    </body>

    <!-- The hammer, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.65736 0.08192 0.2" euler="3.14159265 0 0">
      <freejoint name="tool_free"/>
      <geom name="handle" class="tool" size="0.006 0.07 0.005" pos="-0.02294 0.03277 0" euler="0 0 0.610865" rgba="0.85 0.2 0.15 1" mass="0.05"/>
      <geom name="head" class="tool" size="0.012 0.012 0.03" pos="-0.05736 0.08192 0" euler="0 0 0.610865" rgba="0.25 0.3 0.85 1" mass="0.8"/>
      <site name="face" pos="-0.05736 0.08192 0.03" size="0.002" group="4"/>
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
