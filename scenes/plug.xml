<!-- Task `plug` (src/tasks/plug.rs): the gripper holds a two-pin plug and inserts it into a
     socket that can slide compliantly on the table, as in the paper.
     Tolerances: round pins 4 mm in diameter with rounded tips, 15 mm long, 19 mm apart; square
     holes 5 x 5 mm, 20 mm deep, no chamfer (0.5 mm clearance per side); the socket slides
     +-10 mm in x and y on springs (300 N/m),
     damping 8 N s/m, friction 0.3 N. Success: both pin tips >= 10 mm deep inside their holes.
     Frames: `fixture` (mocap) = task frame on the table; the `tool` frame is its grasp frame
     (= the tcp while held; z points down, toward the pins; its y axis is the world's -y at
     yaw 0, so pin_l, at tool y = +9.5 mm, meets hole_l at task-frame y = -9.5 mm). -->
<mujoco model="plug">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <!-- contype 4: touches the arm and tools (contype 1) but not the table or other fixture parts. -->
      <geom type="box" contype="4" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"
            solref="0.004 1" rgba="0.93 0.93 0.9 1"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="tool">
      <geom type="box" contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"
            solref="0.004 1"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0">
      <!-- Demo waypoints (tcp frames in the task frame): pin tips 10 mm above the socket top;
           inserted 16.5 mm (housing pressed 1.5 mm onto the socket). -->
      <site name="start" class="wp" pos="0 0 0.073" euler="3.14159265 0 0"/>
      <site name="insert" class="wp" pos="0 0 0.0465" euler="3.14159265 0 0"/>
      <camera name="closeup" pos="0.16 -0.16 0.16" xyaxes="0.7071 0.7071 0 -0.4 0.4 0.825" fovy="40"/>
      <geom name="socket_plate" type="box" size="0.045 0.045 0.002" pos="0 0 0.002" class="fixture"
            rgba="0.55 0.55 0.6 1" contype="0" conaffinity="0"/>
      <body name="socket" pos="0 0 0.004">
        <joint name="socket_x" type="slide" axis="1 0 0" range="-0.01 0.01" stiffness="300"
               damping="8" frictionloss="0.3" armature="0.01"/>
        <joint name="socket_y" type="slide" axis="0 1 0" range="-0.01 0.01" stiffness="300"
               damping="8" frictionloss="0.3" armature="0.01"/>
        <!-- Base below the holes (dark: the hole bottoms). z 0 .. 0.006 in this body. -->
        <geom class="fixture" size="0.02 0.025 0.003" pos="0 0 0.003" rgba="0.15 0.15 0.15 1" mass="0.08"/>
        <!-- Hole layer z 0.006 .. 0.026: three full-width bars across y, and two strips per
             hole along x, leaving two 5 x 5 mm holes centred at y = -+0.0095. -->
        <geom class="fixture" size="0.02 0.0065 0.01" pos="0 -0.0185 0.016" mass="0.03"/>
        <geom class="fixture" size="0.02 0.007 0.01" pos="0 0 0.016" mass="0.03"/>
        <geom class="fixture" size="0.02 0.0065 0.01" pos="0 0.0185 0.016" mass="0.03"/>
        <geom class="fixture" size="0.00875 0.0025 0.01" pos="-0.01125 -0.0095 0.016" mass="0.01"/>
        <geom class="fixture" size="0.00875 0.0025 0.01" pos="0.01125 -0.0095 0.016" mass="0.01"/>
        <geom class="fixture" size="0.00875 0.0025 0.01" pos="-0.01125 0.0095 0.016" mass="0.01"/>
        <geom class="fixture" size="0.00875 0.0025 0.01" pos="0.01125 0.0095 0.016" mass="0.01"/>
        <!-- Success regions: the holes from their bottom up to 10 mm below the socket top. -->
        <site name="hole_l_deep" class="fixture" pos="0 -0.0095 0.011" size="0.0025 0.0025 0.005"/>
        <site name="hole_r_deep" class="fixture" pos="0 0.0095 0.011" size="0.0025 0.0025 0.005"/>
      </body>
    </body>

    <!-- The plug, placed in the hand at reset (weld `grasp`). -->
    <body name="tool" pos="0.6 0 0.073" euler="3.14159265 0 0">
      <freejoint name="tool_free"/>
      <geom name="housing" class="tool" size="0.01 0.02 0.015" pos="0 0 0.003" rgba="0.12 0.12 0.13 1" mass="0.04"/>
      <!-- Round pins, 4 mm in diameter with rounded tips (capsules), 15 mm long below the housing. -->
      <geom name="pin_l" class="tool" type="capsule" size="0.002 0.0055" pos="0 0.0095 0.0255" rgba="0.85 0.7 0.3 1" mass="0.004"/>
      <geom name="pin_r" class="tool" type="capsule" size="0.002 0.0055" pos="0 -0.0095 0.0255" rgba="0.85 0.7 0.3 1" mass="0.004"/>
      <site name="pin_l_tip" pos="0 0.0095 0.033" size="0.001" group="4"/>
      <site name="pin_r_tip" pos="0 -0.0095 0.033" size="0.001" group="4"/>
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
