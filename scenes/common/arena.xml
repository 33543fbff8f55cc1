<!-- The arena shared by every scene: compiler and visual settings chosen for fast 64x64 software
     rendering (no shadow map, no multisampling), physics options, the table, lights, and the
     40x40 cm task space outline (geom group 3: shown to people, hidden from the wrist camera). -->
<mujoco model="arena">
  <compiler angle="radian" eulerseq="XYZ" autolimits="true" texturedir="../assets/textures"
            meshdir="../assets/meshes"/>
  <!-- 1/480 s physics step: 16 steps per 30 Hz control period. -->
  <option timestep="0.00208333333" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <!-- Fixed model statistics: MuJoCo scales the cameras' near clip plane (map/znear) by the
       model's extent, so without this the backdrop walls would push it out to ~9 cm and clip
       objects right under the wrist camera. extent 2 → near plane 2 cm. -->
  <statistic extent="2" center="0.5 0 0.3"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="640" offheight="480" fovy="45"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <map znear="0.01" zfar="20"/>
  </visual>
  <asset>
    <texture name="table_tex" type="2d" builtin="flat" width="256" height="256"
             rgb1="0.62 0.55 0.45" rgb2="0.55 0.48 0.38" mark="random" random="0.08"
             markrgb="0.5 0.43 0.33"/>
    <material name="table" texture="table_tex" texrepeat="4 4" specular="0.1" shininess="0.1"/>
    <texture name="floor_tex" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.32 0.34 0.36" rgb2="0.28 0.30 0.32"/>
    <material name="floor" texture="floor_tex" texrepeat="8 8"/>
    <material name="backdrop" rgba="0.62 0.67 0.72 1" specular="0" shininess="0"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.6 -0.6 2.0" dir="0 0.3 -1" directional="true" castshadow="false"
           diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" material="floor" contype="0"
          conaffinity="0"/>
    <!-- Table top at z = 0, 1.0 x 1.2 m, in front of the robot. -->
    <geom name="table" type="box" pos="0.55 0 -0.025" size="0.5 0.6 0.025" material="table"
          contype="2" conaffinity="3" friction="0.8 0.005 0.0001"/>
    <geom name="pedestal" type="cylinder" pos="0 0 -0.4" size="0.12 0.35" rgba="0.2 0.2 0.22 1"
          contype="0" conaffinity="0"/>
    <!-- Task space: 40 x 40 cm centred at (0.6, 0); see config `task_space`. -->
    <geom name="task_space" type="box" pos="0.6 0 0.0005" size="0.2 0.2 0.0005"
          rgba="0.2 0.6 1 0.15" group="3" contype="0" conaffinity="0"/>
    <!-- Backdrop walls for the third-person camera (group 3, so the wrist camera never draws
         them; a skybox would cost the 64x64 wrist render ~25 %). -->
    <geom name="backdrop_back" type="box" pos="-1.6 0 0.5" size="0.01 3 1.5" material="backdrop" group="3"
          contype="0" conaffinity="0"/>
    <geom name="backdrop_side" type="box" pos="0 2.2 0.5" size="3 0.01 1.5" material="backdrop" group="3"
          contype="0" conaffinity="0"/>
    <camera name="scene" pos="1.55 -0.95 0.95" xyaxes="0.55 0.835 0 -0.38 0.25 0.89" fovy="45"/>
  </worldbody>
</mujoco>
