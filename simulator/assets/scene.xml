<!--
  The tabletop scene of the paper's real set-up (ALGORITHM.md, Table 2), without the robot.
  simulator/world.py loads this file with mujoco.MjSpec and attaches robosuite's Baxter
  (robots/baxter/robot.xml) at the frame "robot_mount", whose origin is the Baxter base frame
  (the world frame of the composed model IS the robot base frame: x forward, y left, z up).
  The table top and the fixed Kinect-like camera are included from table.xml and camera.xml.
  This file loads and steps on its own (tests/simulator check it).
-->
<mujoco model="fuzzygrasp_tabletop">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
    <map znear="0.05" zfar="20"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.25 0.25 0.25" specular="0.05 0.05 0.05"/>
  </visual>
  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.32 0.33 0.35" rgb2="0.28 0.29 0.31" width="256" height="256"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8"/>
  </asset>
  <include file="table.xml"/>
  <worldbody>
    <!-- Baxter's pedestal puts the base frame 0.93 m above the floor. -->
    <geom name="floor" type="plane" pos="0 0 -0.93" size="4 4 0.05" material="floor_mat"/>
    <light name="key" pos="0.6 0.4 1.6" dir="0 -0.2 -1" directional="false" castshadow="false" diffuse="0.35 0.35 0.35"/>
    <light name="fill" pos="1.4 -0.6 1.2" dir="-0.6 0.4 -1" directional="false" castshadow="false" diffuse="0.15 0.15 0.15"/>
    <frame name="robot_mount" pos="0 0 0"/>
  </worldbody>
  <include file="camera.xml"/>
</mujoco>
