<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Yogurt pot, 150 g, sealed: 62 x 62 x 72 mm, 0.16 kg (typical: 150 g of yogurt + 10 g pot),
     polypropylene, friction 0.35. Source: generated. -->
<mujoco model="yogurt_pot">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="yogurt_pot" file="meshes/yogurt_pot.obj"/>
  </asset>
  <worldbody>
    <body name="yogurt_pot">
      <geom name="yogurt_pot_0" type="mesh" mesh="yogurt_pot" pos="0 0 0" mass="0.16" friction="0.35 0.005 0.0001" condim="4" rgba="0.9 0.9 0.92 1"/>
    </body>
  </worldbody>
</mujoco>
