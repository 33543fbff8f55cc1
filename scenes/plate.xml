<!-- Task `plate` (src/tasks/plate.rs): the gripper holds a plate upright by its rim and inserts
     it into one specific slot (the 4th of 5, counted along +x) of a dish rack, then lets go.
     Tolerances: plate 4 mm thick, 180 mm across; slots 12 mm wide between 4 mm dividers (16 mm
     pitch), 70 mm deep: 4 mm clearance per side. Success: the plate's lowest rim point rests in
     the target slot (within its 12 mm width, <= 20 mm above the rack floor) and the plate's
     centre is >= 85 mm above the table (standing), after release.
     Frames: `fixture` (mocap) = task frame on the table; the `tool` frame is the plate's grasp
     frame at its top rim (= the tcp while held; z points down, through the plate's centre). -->
<mujoco model="plate">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <geom type="box" contype="4" conaffinity="1" condim="3" friction="0.5 0.005 0.0001"
            solref="0.004 1" rgba="0.78 0.8 0.84 1"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="tool">
      <geom contype="1" conaffinity="1" condim="3" friction="0.5 0.005 0.0001" solref="0.004 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0" childclass="fixture">
      <!-- Demo waypoints (tcp frames, over the target slot at x = +16 mm): plate bottom 10 mm
           above the dividers; plate bottom 3 mm above the rack floor, where the gripper lets go. -->
      <site name="start" class="wp" pos="0.016 0 0.26" euler="3.14159265 0 0"/>
      <site name="insert" class="wp" pos="0.016 0 0.183" euler="3.14159265 0 0"/>
      <camera name="closeup" pos="0.32 -0.3 0.3" xyaxes="0.6839 0.7295 0 -0.3271 0.3066 0.8939" fovy="45"/>
      <!-- Rack: floor 100 x 160 x 10 mm; six dividers 4 mm thick, 140 mm long, 70 mm tall. -->
      <geom name="rack_floor" size="0.05 0.08 0.005" pos="0 0 0.005" rgba="0.35 0.5 0.7 1"/>
      <geom size="0.002 0.07 0.035" pos="-0.040 0 0.045"/>
      <geom size="0.002 0.07 0.035" pos="-0.024 0 0.045"/>
      <geom size="0.002 0.07 0.035" pos="-0.008 0 0.045"/>
      <geom size="0.002 0.07 0.035" pos="0.008 0 0.045"/>
      <geom size="0.002 0.07 0.035" pos="0.024 0 0.045"/>
      <geom size="0.002 0.07 0.035" pos="0.040 0 0.045"/>
      <!-- Success region: the target slot's bottom 20 mm (floor at z = 0.01). -->
      <site name="slot_bottom" pos="0.016 0 0.019" size="0.006 0.07 0.011"/>
    </body>

    <!-- The plate, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.616 0 0.26" euler="3.14159265 0 0">
      <freejoint name="tool_free"/>
      <geom name="plate" class="tool" type="cylinder" size="0.09 0.002" pos="0 0 0.08" euler="0 1.5707963 0"
            rgba="0.96 0.96 0.93 1" mass="0.15"/>
      <geom name="plate_rim" type="cylinder" size="0.0905 0.0015" pos="0 0 0.08" euler="0 1.5707963 0"
            rgba="0.2 0.35 0.75 1" contype="0" conaffinity="0" mass="0"/>
      <site name="plate_center" pos="0 0 0.08" size="0.002" group="4"/>
      <site name="plate_bottom" pos="0 0 0.17" size="0.002" group="4"/>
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
