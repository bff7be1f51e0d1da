<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Steel weight with knob, 2 kg: 60 x 60 x 110 mm, 2.1086 kg (steel 7850 kg/m^3 x 268.6 cm^3),
     steel, friction 0.4. Source: generated.
     Not graspable: 2.1 kg, more than the 0.82 kg two 20 N fingers hold on steel (friction 0.4, safety 2). -->
<mujoco model="steel_weight_2kg">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: 2.1 kg, more than the 0.82 kg two 20 N fingers hold on steel (friction 0.4, safety 2)"/>
  </custom>
  <worldbody>
    <body name="steel_weight_2kg">
      <geom name="steel_weight_2kg_0" type="cylinder" size="0.03 0.045" pos="0 0 0.045" mass="1.997582" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="steel_weight_2kg_1" type="cylinder" size="0.015 0.01" pos="0 0 0.1" mass="0.110977" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
    </body>
  </worldbody>
</mujoco>
