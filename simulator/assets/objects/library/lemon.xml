<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Lemon, lying: 72 x 54 x 54 mm, 0.1038 kg (fruit 950 kg/m^3 x 109.3 cm^3),
     fruit, friction 0.5. Source: generated. -->
<mujoco model="lemon">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="lemon" file="meshes/lemon.obj"/>
  </asset>
  <worldbody>
    <body name="lemon">
      <geom name="lemon_0" type="mesh" mesh="lemon" pos="0 0 0" mass="0.103841" friction="0.5 0.005 0.0003" condim="6" rgba="0.95 0.85 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
