<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     L-shaped wooden block (25 mm cells), lying: 50 x 75 x 20 mm, 0.036 kg (beech 720 kg/m^3 x 50.0 cm^3),
     beech, friction 0.45. Source: generated. -->
<mujoco model="l_block">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="l_block">
      <geom name="l_block_0" type="box" size="0.0125 0.0375 0.01" pos="-0.0125 0 0.01" mass="0.027" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.6 0.35 1"/>
      <geom name="l_block_1" type="box" size="0.0125 0.0125 0.01" pos="0.0125 -0.025 0.01" mass="0.009" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.6 0.35 1"/>
    </body>
  </worldbody>
</mujoco>
