<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Vinyl eraser: 62 x 22 x 12 mm, 0.0246 kg (vinyl_eraser 1500 kg/m^3 x 16.4 cm^3),
     vinyl_eraser, friction 0.8. Source: generated. -->
<mujoco model="eraser">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="eraser">
      <geom name="eraser_0" type="box" size="0.031 0.011 0.006" pos="0 0 0.006" mass="0.024552" friction="0.8 0.005 0.0001" condim="4" rgba="0.95 0.95 0.95 1"/>
    </body>
  </worldbody>
</mujoco>
