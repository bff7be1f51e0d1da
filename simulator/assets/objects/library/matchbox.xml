<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Matchbox, full: 53 x 36 x 16 mm, 0.01 kg (typical: 6 g box + ~40 matches),
     paperboard, friction 0.45. Source: generated. -->
<mujoco model="matchbox">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="matchbox">
      <geom name="matchbox_0" type="box" size="0.0265 0.018 0.008" pos="0 0 0.008" mass="0.01" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.2 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
