<!-- The arm: a 7-DOF arm with Sawyer's kinematics (Rethink Robotics' public URDF: offsets, joint
     axes, limits, efforts; see ../../README.md "The robot"), primitive visual/collision geometry,
     gravity-compensated links, position servos, a one-actuator parallel-jaw gripper, the `tcp`
     site and the `wrist` camera. Included by every scene (after arena.xml); not a scene itself. -->
<mujoco model="arm">
  <default>
    <default class="arm">
      <joint axis="0 0 1" damping="2" armature="0.05" limited="true"/>
      <geom type="capsule" contype="1" conaffinity="1" group="1" rgba="0.72 0.12 0.12 1"
            friction="1 0.005 0.0001" condim="3"/>
      <position ctrllimited="true" forcelimited="true"/>
      <default class="arm_dark">
        <geom rgba="0.18 0.18 0.2 1"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.045" damping="5" armature="0.01"/>
        <geom type="box" rgba="0.25 0.25 0.27 1" friction="1.5 0.01 0.0001" condim="4"
              solref="0.004 1" solimp="0.95 0.99 0.001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Robot base frame R = world frame; it sits on the table top (z = 0). -->
    <body name="base" pos="0 0 0" childclass="arm">
      <geom type="cylinder" size="0.09 0.04" pos="0 0 0.04" class="arm_dark" mass="8"/>
      <body name="l0" pos="0 0 0.08" gravcomp="1">
        <joint name="j0" range="-3.0503 3.0503"/>
        <geom fromto="0 0 0.02 0 0 0.2" size="0.075" mass="3.3"/>
        <geom fromto="0 0 0.237 0.081 0.0 0.237" size="0.065" mass="2.0"/>
        <body name="l1" pos="0.081 0.05 0.237" euler="-1.5707963 1.5707963 0" gravcomp="1">
          <joint name="j1" range="-3.8095 2.2736"/>
          <geom type="cylinder" fromto="0 0 -0.07 0 0 0.05" size="0.07" class="arm_dark" mass="2.0"/>
          <geom fromto="0 0 0 0 -0.14 0.1425" size="0.06" mass="2.5"/>
          <body name="l2" pos="0 -0.14 0.1425" euler="1.5707963 0 0" gravcomp="1">
            <joint name="j2" range="-3.0426 3.0426"/>
            <geom fromto="0 0 -0.02 0 0 0.2" size="0.055" mass="1.0"/>
            <geom fromto="0 0 0.26 0 -0.042 0.26" size="0.055" mass="0.7"/>
            <body name="l3" pos="0 -0.042 0.26" euler="-1.5707963 0 0" gravcomp="1">
              <joint name="j3" range="-3.0439 3.0439"/>
              <geom type="cylinder" fromto="0 0 -0.05 0 0 0.05" size="0.06" class="arm_dark" mass="1.0"/>
              <geom fromto="0 -0.125 -0.1265 0 -0.125 0 " size="0.05" mass="0.8"/>
              <geom fromto="0 0 0 0 -0.125 0" size="0.05" mass="0.7"/>
              <body name="l4" pos="0 -0.125 -0.1265" euler="1.5707963 0 0" gravcomp="1">
                <joint name="j4" range="-2.9761 2.9761"/>
                <geom fromto="0 0 0.03 0 0 0.24" size="0.045" mass="0.9"/>
                <geom fromto="0 0.031 0.275 0 0 0.24" size="0.045" mass="0.2"/>
                <body name="l5" pos="0 0.031 0.275" euler="-1.5707963 0 0" gravcomp="1">
                  <joint name="j5" range="-2.9761 2.9761"/>
                  <geom type="cylinder" fromto="0 0 -0.045 0 0 0.045" size="0.045" class="arm_dark" mass="0.8"/>
                  <geom fromto="0 0 0 0 -0.11 0" size="0.04" mass="0.8"/>
                  <body name="l6" pos="0 -0.11 0.1053" euler="-1.5707963 -0.17453 3.1415927" gravcomp="1">
                    <joint name="j6" range="-4.7124 4.7124"/>
                    <geom type="cylinder" fromto="0 0 -0.06 0 0 0.0245" size="0.04" class="arm_dark" mass="0.3"/>
                    <!-- Hand frame: (0, 0, 0.0245), rpy (0, 0, pi/2) on l6; z = approach axis. -->
                    <body name="hand" pos="0 0 0.0245" euler="0 0 1.5707963" gravcomp="1">
                      <geom type="box" size="0.03 0.065 0.022" pos="0 0 0.022" class="arm_dark" mass="0.6"/>
                      <!-- Wrist camera: on the hand, 5.5 cm off the gripper axis, looking along
                           +z (MuJoCo cameras look along their -z); the finger tips sit at the
                           bottom edge of the image. -->
                      <geom type="box" size="0.018 0.022 0.012" pos="0.048 0 0.02" rgba="0.1 0.1 0.1 1" mass="0.05"/>
                      <camera name="wrist" pos="0.055 0 0.035" xyaxes="0 1 0 0.978 0 0.208" fovy="62"/>
                      <body name="finger_l" pos="0 0 0.044" gravcomp="1">
                        <joint name="finger_l" class="finger"/>
                        <geom class="finger" size="0.011 0.005 0.03" pos="0 0.006 0.03" mass="0.05"/>
                        <geom class="finger" size="0.011 0.003 0.012" pos="0 0.0025 0.05" rgba="0.1 0.1 0.1 1" mass="0.01"/>
                      </body>
                      <body name="finger_r" pos="0 0 0.044" gravcomp="1">
                        <joint name="finger_r" class="finger" axis="0 -1 0"/>
                        <geom class="finger" size="0.011 0.005 0.03" pos="0 -0.006 0.03" mass="0.05"/>
                        <geom class="finger" size="0.011 0.003 0.012" pos="0 -0.0025 0.05" rgba="0.1 0.1 0.1 1" mass="0.01"/>
                      </body>
                      <!-- Tool-centre point: between the finger pads, 10 cm from the flange;
                           x forward along the hand, z along the approach axis. -->
                      <site name="tcp" pos="0 0 0.094" euler="0 0 -1.5707963" size="0.004" rgba="0 1 0 1" group="4"/>
                      <site name="hold" pos="0 0 0.094" euler="0 0 -1.5707963" size="0.002" group="4"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint name="finger_couple" joint1="finger_r" joint2="finger_l" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <contact>
    <exclude body1="base" body2="l0"/>
    <exclude body1="base" body2="l1"/>
    <exclude body1="hand" body2="finger_l"/>
    <exclude body1="hand" body2="finger_r"/>
    <exclude body1="finger_l" body2="finger_r"/>
    <exclude body1="l5" body2="hand"/>
  </contact>

  <actuator>
    <!-- Position servos; gains as public MuJoCo Sawyer models use (800/800/500), efforts and
         limits from the URDF. Joint velocity limits are enforced by the controller. -->
    <position name="j0" joint="j0" class="arm" kp="3200" dampratio="1" ctrlrange="-3.0503 3.0503" forcerange="-80 80"/>
    <position name="j1" joint="j1" class="arm" kp="3200" dampratio="1" ctrlrange="-3.8095 2.2736" forcerange="-80 80"/>
    <position name="j2" joint="j2" class="arm" kp="3200" dampratio="1" ctrlrange="-3.0426 3.0426" forcerange="-40 40"/>
    <position name="j3" joint="j3" class="arm" kp="3200" dampratio="1" ctrlrange="-3.0439 3.0439" forcerange="-40 40"/>
    <position name="j4" joint="j4" class="arm" kp="2000" dampratio="1" ctrlrange="-2.9761 2.9761" forcerange="-9 9"/>
    <position name="j5" joint="j5" class="arm" kp="2000" dampratio="1" ctrlrange="-2.9761 2.9761" forcerange="-9 9"/>
    <position name="j6" joint="j6" class="arm" kp="2000" dampratio="1" ctrlrange="-4.7124 4.7124" forcerange="-9 9"/>
    <!-- Gripper: one actuator drives finger_l; finger_r follows through finger_couple.
         ctrl 0 = closed, 0.045 = fully open (per finger). Up to 40 N squeeze. -->
    <position name="gripper" joint="finger_l" kp="400" dampratio="1" ctrlrange="0 0.045" forcerange="-40 40"/>
  </actuator>

</mujoco>
