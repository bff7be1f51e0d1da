<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Square nut with handle (robosuite nut-assembly), PLA: 123 x 87.5 x 20 mm, 0.1665 kg (pla 1240 kg/m^3 x 134.3 cm^3),
     pla, friction 0.4. Source: robosuite 1.5.2 objects/square-nut.xml (MIT), boxes re-cut without overlap. -->
<mujoco model="square_nut">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="square_nut">
      <geom name="square_nut_0" type="box" size="0.0105 0.04375 0.01" pos="-0.051 0 0.01" mass="0.04557" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="square_nut_1" type="box" size="0.0105 0.04375 0.01" pos="0.0155 0 0.01" mass="0.04557" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="square_nut_2" type="box" size="0.02275 0.0105 0.01" pos="-0.01775 0.03325 0.01" mass="0.023696" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="square_nut_3" type="box" size="0.02275 0.0105 0.01" pos="-0.01775 -0.03325 0.01" mass="0.023696" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
      <geom name="square_nut_4" type="box" size="0.01775 0.015875 0.01" pos="0.04375 0 0.01" mass="0.027953" friction="0.4 0.005 0.0001" condim="4" rgba="0.75 0.55 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
