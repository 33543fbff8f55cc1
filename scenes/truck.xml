<!-- Target reaching object: a toy tipper truck (19.7 x 10.4 cm, 10.6 cm tall). Yaw and heading
     are visible from above through the red cab with its white stripe and black hatch (+x), the
     yellow bed with hazard stripes and a sand heap (-x), and the four wheels. The body `object`
     is a mocap body: its pose is set at run time (src/tasks/reach.rs); the frame is the centre
     of the truck on the table, +x towards the cab. -->
<mujoco model="truck">
  <include file="common/arena.xml"/>
  <include file="common/robot.xml"/>
  <default>
    <default class="object">
      <geom contype="2" conaffinity="3" group="0" friction="0.8 0.005 0.0001"/>
      <default class="wheel">
        <geom type="cylinder" size="0.022 0.01" euler="1.5707963 0 0" rgba="0.08 0.08 0.08 1"/>
      </default>
    </default>
  </default>
  <asset>
    <texture name="truck_cab" type="2d" file="reach_truck_cab.png"/>
    <texture name="truck_bed" type="2d" file="reach_truck_bed.png"/>
    <material name="truck_cab" texture="truck_cab" specular="0.4" shininess="0.5"/>
    <material name="truck_bed" texture="truck_bed" specular="0.2"/>
  </asset>
  <worldbody>
    <body name="object" mocap="true" pos="0.6 0 0" childclass="object">
      <geom name="chassis" type="box" size="0.095 0.034 0.008" pos="0 0 0.03" rgba="0.3 0.3 0.32 1"/>
      <geom name="bumper" type="box" size="0.004 0.04 0.008" pos="0.098 0 0.026" rgba="0.75 0.75 0.78 1"/>
      <geom name="wheel_fl" class="wheel" pos="0.058 0.042 0.022"/>
      <geom name="wheel_fr" class="wheel" pos="0.058 -0.042 0.022"/>
      <geom name="wheel_bl" class="wheel" pos="-0.058 0.042 0.022"/>
      <geom name="wheel_br" class="wheel" pos="-0.058 -0.042 0.022"/>
      <geom name="cab" type="box" size="0.03 0.04 0.031" pos="0.062 0 0.069" material="truck_cab"/>
      <geom name="windscreen" type="box" size="0.0012 0.034 0.014" pos="0.0925 0 0.08" rgba="0.55 0.8 0.95 1"/>
      <geom name="roof_light" type="box" size="0.005 0.022 0.004" pos="0.07 0 0.102" rgba="1 0.55 0.05 1"/>
      <geom name="bed" type="box" size="0.056 0.044 0.021" pos="-0.038 0 0.059" material="truck_bed"/>
    </body>
  </worldbody>
</mujoco>
