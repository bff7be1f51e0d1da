<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Rubber door wedge: 120 x 40 x 30 mm, 0.0922 kg (rubber 1200 kg/m^3 x 76.8 cm^3),
     rubber, friction 0.9. Source: generated. -->
<mujoco model="door_wedge">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="door_wedge" file="meshes/door_wedge.obj"/>
  </asset>
  <worldbody>
    <body name="door_wedge">
      <geom name="door_wedge_0" type="mesh" mesh="door_wedge" pos="0 0 0" mass="0.09216" friction="0.9 0.005 0.0001" condim="4" rgba="0.25 0.25 0.25 1"/>
    </body>
  </worldbody>
</mujoco>
