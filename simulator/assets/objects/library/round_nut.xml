<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Round nut with handle (robosuite nut-assembly), PLA: 139 x 107.4 x 20 mm, 0.1818 kg (pla 1240 kg/m^3 x 146.6 cm^3),
     pla, friction 0.4. Source: robosuite 1.5.2 objects/round-nut.xml (MIT), re-cut without overlap.
     The ring is octagonal, as robosuite draws it. -->
<mujoco model="round_nut">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="round_nut_side" file="meshes/round_nut_side.obj"/>
  </asset>
  <worldbody>
    <body name="round_nut">
      <geom name="round_nut_0" type="mesh" mesh="round_nut_side" pos="0 0 0.01" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_1" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0.92388 0 0 0.382683" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_2" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0.707107 0 0 0.707107" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_3" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0.382683 0 0 0.92388" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_4" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0 0 0 1" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_5" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0.382683 0 0 -0.92388" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_6" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0.707107 0 0 -0.707107" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_7" type="mesh" mesh="round_nut_side" pos="0 0 0.01" quat="0.92388 0 0 -0.382683" mass="0.019623" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="round_nut_8" type="box" size="0.015775 0.015875 0.01" pos="0.069475 0 0.01" mass="0.024842" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
