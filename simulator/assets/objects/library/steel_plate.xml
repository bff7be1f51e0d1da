<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Steel plate 100 x 50 x 5 mm: 100 x 50 x 5 mm, 0.1963 kg (steel 7850 kg/m^3 x 25.0 cm^3),
     steel, friction 0.4. Source: generated. -->
<mujoco model="steel_plate">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="steel_plate">
      <geom name="steel_plate_0" type="box" size="0.05 0.025 0.0025" pos="0 0 0.0025" mass="0.19625" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
    </body>
  </worldbody>
</mujoco>
