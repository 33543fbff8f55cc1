<!-- Task `lid` (src/tasks/lid.rs): the gripper lifts the hinged lid of a box to upright by a
     fin on the lid's top: grasp the fin (closing the fingers on it; no weld, friction only),
     swing it 100 deg about the hinge, let go. The lid then falls onto its stop at 110 deg.
     The hinge is on the box's -x side (toward the robot), so the lid swings up toward the robot
     and the gripper ends pointing away from it; the box is turned -45 deg in the task frame (see
     `box_frame`).
     Hinge: range 0 .. 110 deg, friction 0.01 N m, damping 0.02 N m s. Lid 0.12 kg.
     Tolerances: fin 12 mm thick, 40 mm wide, 24 mm tall; the fingers open to 39 mm around it
     (13.5 mm clearance per side) and close with about 2 N. Success: lid angle >= 70 deg.
     Frames: `fixture` (mocap) = task frame on the table. -->
<mujoco model="lid">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="fixture">
      <geom type="box" contype="4" conaffinity="1" condim="3" friction="0.8 0.005 0.0001"
            solref="0.004 1" rgba="0.72 0.58 0.4 1"/>
      <site type="box" group="4" rgba="0 1 0 0.3"/>
    </default>
    <default class="wp">
      <site type="sphere" size="0.003" group="4" rgba="1 0 1 0.5"/>
    </default>
  </default>
  <worldbody>
    <body name="fixture" mocap="true" pos="0.6 0 0" childclass="fixture">
     <!-- The box sits turned -45 deg in the task frame: with the object yaw within +-45 deg the
          lid then swings toward directions -90 .. 0 deg, where the arm stays clear of its wrist
          singularity along the whole swing (turned 0 deg, about 2 % of poses near +30 deg lost
          the grasp there). -->
     <body name="box_frame" euler="0 0 -0.78539816">
      <!-- Demo waypoints (tcp frames): fingers open, 18 mm above the fin's top; around the fin
           (finger tips 2 mm above the lid); the hinge axis (z = opening direction). -->
      <site name="start" class="wp" pos="0.055 0 0.13" euler="3.14159265 0 0"/>
      <site name="grasp" class="wp" pos="0.055 0 0.1" euler="3.14159265 0 0"/>
      <site name="hinge_axis" class="wp" pos="-0.07 0 0.08" euler="1.5707963 0 0"/>
      <camera name="closeup" pos="0.3 -0.3 0.3" xyaxes="0.7071 0.7071 0 -0.3015 0.3015 0.9045" fovy="45"/>
      <!-- The box: 140 x 180 x 80 mm. -->
      <geom name="box" size="0.07 0.09 0.04" pos="0 0 0.04"/>
      <geom name="box_inside" size="0.064 0.084 0.0005" pos="0 0 0.0801" rgba="0.3 0.22 0.14 1" contype="0" conaffinity="0"/>
      <geom name="box_band" size="0.0702 0.0902 0.005" pos="0 0 0.07" rgba="0.55 0.4 0.25 1" contype="0" conaffinity="0"/>
      <body name="lid" pos="-0.07 0 0.08">
        <joint name="lid" type="hinge" axis="0 -1 0" range="0 1.9198622" frictionloss="0.01" damping="0.02" armature="0.001"/>
        <geom name="lid" size="0.0725 0.092 0.003" pos="0.0725 0 0.003" rgba="0.8 0.25 0.2 1" mass="0.1"/>
        <geom name="fin" size="0.006 0.02 0.012" pos="0.125 0 0.018" rgba="0.95 0.85 0.3 1" mass="0.02"/>
      </body>
     </body>
    </body>
  </worldbody>
</mujoco>
