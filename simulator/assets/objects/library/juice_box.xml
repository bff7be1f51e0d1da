<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Juice box, 200 ml, full, standing: 63 x 40 x 105 mm, 0.215 kg (typical: 200 ml of juice + 10 g carton),
     paperboard, friction 0.45. Source: generated. -->
<mujoco model="juice_box">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="juice_box">
      <geom name="juice_box_0" type="box" size="0.0315 0.02 0.0525" pos="0 0 0.0525" mass="0.215" friction="0.45 0.005 0.0001" condim="4" rgba="0.3 0.7 0.25 1"/>
    </body>
  </worldbody>
</mujoco>
