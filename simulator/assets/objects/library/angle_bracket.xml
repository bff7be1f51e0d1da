<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Aluminium angle 40 x 40 x 4 mm, 50 mm long, one flange down: 50 x 40 x 40 mm, 0.041 kg (aluminium 2700 kg/m^3 x 15.2 cm^3),
     aluminium, friction 0.45. Source: generated.
     Not graspable: its 4 mm flanges are too thin to pinch from above, and lengthwise its L-shaped ends do not face each other over the tips' width. -->
<mujoco model="angle_bracket">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: its 4 mm flanges are too thin to pinch from above, and lengthwise its L-shaped ends do not face each other over the tips' width"/>
  </custom>
  <worldbody>
    <body name="angle_bracket">
      <geom name="angle_bracket_0" type="box" size="0.025 0.02 0.002" pos="0 0 0.002" mass="0.0216" friction="0.45 0.005 0.0001" condim="4" rgba="0.75 0.76 0.78 1"/>
      <geom name="angle_bracket_1" type="box" size="0.025 0.002 0.018" pos="0 0.018 0.022" mass="0.01944" friction="0.45 0.005 0.0001" condim="4" rgba="0.75 0.76 0.78 1"/>
    </body>
  </worldbody>
</mujoco>
