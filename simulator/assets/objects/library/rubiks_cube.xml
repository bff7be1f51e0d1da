<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Rubik's cube, 57 mm: 57 x 57 x 57 mm, 0.1 kg (typical (hollow ABS mechanism)),
     abs, friction 0.4. Source: generated. -->
<mujoco model="rubiks_cube">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="rubiks_cube">
      <geom name="rubiks_cube_0" type="box" size="0.0285 0.0285 0.0285" pos="0 0 0.0285" mass="0.1" friction="0.4 0.005 0.0001" condim="4" rgba="0.9 0.15 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
