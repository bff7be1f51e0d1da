<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Pill bottle with cap, half full: 42 x 42 x 80 mm, 0.045 kg (typical: 20 g bottle and cap + 25 g of pills),
     hdpe, friction 0.35. Source: generated. -->
<mujoco model="pill_bottle">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="pill_bottle">
      <geom name="pill_bottle_0" type="cylinder" size="0.02 0.0325" pos="0 0 0.0325" mass="0.035873" friction="0.35 0.005 0.0001" condim="4" rgba="0.9 0.55 0.15 1"/>
      <geom name="pill_bottle_1" type="cylinder" size="0.021 0.0075" pos="0 0 0.0725" mass="0.009127" friction="0.35 0.005 0.0001" condim="4" rgba="0.9 0.55 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
