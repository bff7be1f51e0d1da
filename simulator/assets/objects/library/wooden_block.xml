<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Toy building block, 40 mm beech cube: 40 x 40 x 40 mm, 0.0461 kg (beech 720 kg/m^3 x 64.0 cm^3),
     beech, friction 0.45. Source: generated. -->
<mujoco model="wooden_block">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="wooden_block">
      <geom name="wooden_block_0" type="box" size="0.02 0.02 0.02" pos="0 0 0.02" mass="0.04608" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.6 0.35 1"/>
    </body>
  </worldbody>
</mujoco>
