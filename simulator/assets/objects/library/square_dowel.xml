<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Square pine dowel 10 x 10 mm, lying: 150 x 10 x 10 mm, 0.0075 kg (pine 500 kg/m^3 x 15.0 cm^3),
     pine, friction 0.45. Source: generated. -->
<mujoco model="square_dowel">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="square_dowel">
      <geom name="square_dowel_0" type="box" size="0.075 0.005 0.005" pos="0 0 0.005" mass="0.0075" friction="0.45 0.005 0.0001" condim="4" rgba="0.85 0.7 0.45 1"/>
    </body>
  </worldbody>
</mujoco>
