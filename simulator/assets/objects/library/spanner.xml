<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Open-end spanner, 13 mm: 160 x 30 x 6 mm, 0.1397 kg (steel 7850 kg/m^3 x 17.8 cm^3),
     steel, friction 0.4. Source: generated.
     The jaws are drawn solid. -->
<mujoco model="spanner">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="spanner">
      <geom name="spanner_0" type="box" size="0.05 0.007 0.0025" pos="0 0 0.0025" mass="0.05495" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="spanner_1" type="box" size="0.015 0.015 0.003" pos="-0.065 0 0.003" mass="0.04239" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="spanner_2" type="box" size="0.015 0.015 0.003" pos="0.065 0 0.003" mass="0.04239" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
    </body>
  </worldbody>
</mujoco>
