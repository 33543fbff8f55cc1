<!-- Task `screwdriver` (src/tasks/screwdriver.rs): the gripper holds a toy screwdriver, inserts
     its blade into the slotted head of a screw on a toy aeroplane and twists the screw 90 deg
     (clockwise from above), then withdraws.
     The screw turns on a vertical hinge with friction (0.05 N m) and damping; the blade drives
     it only through contact with the walls of the head's slot.
     Tolerances: blade 1.2 mm thick (tip edge rounded), 5 mm wide; slot 2 mm wide, 3 mm deep,
     16 mm long (0.4 mm clearance per side; about 9 deg of free play before the blade bites). Success: screw turned
     >= 80 deg clockwise.
     Frames: `fixture` (mocap) = task frame on the table; the `tool` frame is the screwdriver's
     grasp frame on the handle (= the tcp while held; z points down, toward the blade). -->
<mujoco model="screwdriver">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <geom type="box" contype="4" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"
            solref="0.004 1" rgba="0.95 0.8 0.15 1"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="tool">
      <geom contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001" solref="0.004 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0" childclass="fixture">
      <!-- Demo waypoints (tcp frames): blade tip 15 mm above the screw head; tip 0.5 mm above
           the slot bottom; the same, turned 100 deg clockwise (seen from above). -->
      <site name="start" class="wp" pos="0.01 0 0.155" euler="3.14159265 0 0"/>
      <site name="insert" class="wp" pos="0.01 0 0.1375" euler="3.14159265 0 0"/>
      <site name="twisted" class="wp" pos="0.01 0 0.1375" euler="3.14159265 0 -1.74532925"/>
      <camera name="closeup" pos="0.2 -0.2 0.2" xyaxes="0.7071 0.7071 0 -0.3719 0.3719 0.8505" fovy="40"/>
      <!-- The toy aeroplane: fuselage, wings, tail, nose. -->
      <geom name="fuselage" size="0.09 0.022 0.02" pos="0 0 0.02" rgba="0.15 0.4 0.85 1"/>
      <geom name="wings" size="0.03 0.11 0.004" pos="0.01 0 0.03" rgba="0.9 0.15 0.15 1"/>
      <geom name="tailplane" size="0.015 0.04 0.003" pos="-0.075 0 0.037" rgba="0.9 0.15 0.15 1"/>
      <geom name="fin" size="0.012 0.002 0.008" pos="-0.078 0 0.048" rgba="0.9 0.15 0.15 1"/>
      <geom name="nose" type="cylinder" size="0.018 0.008" pos="0.098 0 0.02" euler="0 1.5707963 0" rgba="0.95 0.8 0.15 1"/>
      <geom name="prop" size="0.002 0.045 0.004" pos="0.108 0 0.02" rgba="0.2 0.2 0.2 1"/>
      <!-- The screw: a slotted head on a vertical hinge, on top of the fuselage. -->
      <body name="screw" pos="0.01 0 0.04">
        <joint name="screw" type="hinge" axis="0 0 1" frictionloss="0.05" damping="0.002" armature="0.0001" limited="false"/>
        <geom name="head_base" size="0.008 0.008 0.0005" pos="0 0 0.0005" rgba="0.75 0.75 0.78 1" mass="0.003"/>
        <geom name="head_a" size="0.008 0.0035 0.0015" pos="0 -0.0045 0.0025" rgba="0.75 0.75 0.78 1" mass="0.003"/>
        <geom name="head_b" size="0.008 0.0035 0.0015" pos="0 0.0045 0.0025" rgba="0.75 0.75 0.78 1" mass="0.003"/>
      </body>
    </body>

    <!-- The screwdriver, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.61 0 0.155" euler="3.14159265 0 0">
      <freejoint name="tool_free"/>
      <geom name="handle" class="tool" type="cylinder" size="0.011 0.04" rgba="0.1 0.65 0.2 1" mass="0.03"/>
      <geom name="shaft" class="tool" type="cylinder" size="0.0025 0.025" pos="0 0 0.065" rgba="0.7 0.7 0.72 1" mass="0.008"/>
      <!-- Blade: 5 mm wide, 1.2 mm thick, its tip edge rounded (a capsule along the blade). -->
      <geom name="blade" class="tool" type="box" size="0.0025 0.0006 0.0027" pos="0 0 0.0927" rgba="0.7 0.7 0.72 1" mass="0.001"/>
      <geom name="blade_tip" class="tool" type="capsule" size="0.0006 0.0019" pos="0 0 0.0954" euler="0 1.5707963 0" rgba="0.7 0.7 0.72 1" mass="0.0002"/>
      <site name="tip" pos="0 0 0.096" size="0.001" group="4"/>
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
