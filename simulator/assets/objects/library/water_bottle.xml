<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Water bottle, 500 ml PET, full: 65 x 65 x 205 mm, 0.52 kg (typical: 500 ml of water + 20 g bottle),
     pet, friction 0.35. Source: generated. -->
<mujoco model="water_bottle">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="water_bottle_shoulder" file="meshes/water_bottle_shoulder.obj"/>
  </asset>
  <worldbody>
    <body name="water_bottle">
      <geom name="water_bottle_0" type="cylinder" size="0.0325 0.075" pos="0 0 0.075" mass="0.452136" friction="0.35 0.005 0.0001" condim="4" rgba="0.55 0.75 0.9 1"/>
      <geom name="water_bottle_1" type="mesh" mesh="water_bottle_shoulder" pos="0 0 0.15" mass="0.056678" friction="0.35 0.005 0.0001" condim="4" rgba="0.55 0.75 0.9 1"/>
      <geom name="water_bottle_2" type="cylinder" size="0.014 0.01" pos="0 0 0.195" mass="0.011187" friction="0.35 0.005 0.0001" condim="4" rgba="0.55 0.75 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
