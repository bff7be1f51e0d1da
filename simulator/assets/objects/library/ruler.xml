<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Wooden ruler, 15 cm: 170 x 30 x 4 mm, 0.0147 kg (beech 720 kg/m^3 x 20.4 cm^3),
     beech, friction 0.45. Source: generated.
     Not graspable: 4 mm thick; the finger tips, 2 mm above the table, let a plate this thin slip (5 mm of steel holds). -->
<mujoco model="ruler">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: 4 mm thick; the finger tips, 2 mm above the table, let a plate this thin slip (5 mm of steel holds)"/>
  </custom>
  <worldbody>
    <body name="ruler">
      <geom name="ruler_0" type="box" size="0.085 0.015 0.002" pos="0 0 0.002" mass="0.014688" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.6 0.35 1"/>
    </body>
  </worldbody>
</mujoco>
