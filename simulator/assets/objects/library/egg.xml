<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Hen's egg, lying: 57 x 44 x 44 mm, 0.06 kg (whole_egg 1030 kg/m^3 x 58.3 cm^3),
     whole_egg, friction 0.4. Source: generated.
     Drawn symmetric (a prolate spheroid), so that it lies level. -->
<mujoco model="egg">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="egg" file="meshes/egg.obj"/>
  </asset>
  <worldbody>
    <body name="egg">
      <geom name="egg_0" type="mesh" mesh="egg" pos="0 0 0" mass="0.060032" friction="0.4 0.005 0.0003" condim="6" rgba="0.92 0.85 0.72 1"/>
    </body>
  </worldbody>
</mujoco>
