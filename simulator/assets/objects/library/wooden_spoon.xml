<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Wooden spoon, lying: 258 x 44 x 12 mm, 0.0279 kg (beech 720 kg/m^3 x 38.8 cm^3),
     beech, friction 0.45. Source: generated. -->
<mujoco model="wooden_spoon">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="wooden_spoon">
      <geom name="wooden_spoon_0" type="ellipsoid" size="0.03 0.022 0.006" pos="-0.1 0 0.006" mass="0.011874" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.6 0.35 1"/>
      <geom name="wooden_spoon_1" type="box" size="0.1 0.007 0.004" pos="0.028 0 0.004" mass="0.016035" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.6 0.35 1"/>
    </body>
  </worldbody>
</mujoco>
