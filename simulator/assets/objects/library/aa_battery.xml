<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     AA battery, lying: 50.5 x 14.5 x 14.5 mm, 0.023 kg (typical alkaline AA),
     steel, friction 0.4. Source: generated. -->
<mujoco model="aa_battery">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="aa_battery">
      <geom name="aa_battery_0" type="cylinder" size="0.00725 0.02525" pos="0 0 0.00725" quat="0.707107 0 0.707107 0" mass="0.023" friction="0.4 0.005 0.0003" condim="6" rgba="0.85 0.6 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
