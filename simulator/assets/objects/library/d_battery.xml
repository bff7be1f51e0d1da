<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     D battery, standing: 34.2 x 34.2 x 61.5 mm, 0.14 kg (typical alkaline D),
     steel, friction 0.4. Source: generated. -->
<mujoco model="d_battery">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="d_battery">
      <geom name="d_battery_0" type="cylinder" size="0.0171 0.03075" pos="0 0 0.03075" mass="0.14" friction="0.4 0.005 0.0001" condim="4" rgba="0.85 0.6 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
