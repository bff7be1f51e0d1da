<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Butter, 250 g block in foil: 110 x 68 x 36 mm, 0.2453 kg (butter 911 kg/m^3 x 269.3 cm^3),
     butter, friction 0.3. Source: generated. -->
<mujoco model="butter_block">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="butter_block">
      <geom name="butter_block_0" type="box" size="0.055 0.034 0.018" pos="0 0 0.018" mass="0.245314" friction="0.3 0.005 0.0001" condim="4" rgba="0.95 0.85 0.4 1"/>
    </body>
  </worldbody>
</mujoco>
