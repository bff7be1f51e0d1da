<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Glass bottle, 200 ml, full: 55.2 x 58.6 x 160 mm, 0.35 kg (typical: 0.15 kg of glass + 0.2 kg of drink),
     glass, friction 0.4. Source: robosuite 1.5.2 objects/meshes/bottle.stl (MIT), scaled 1.0017 x 1.0009 x 1. -->
<mujoco model="bottle">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="robosuite_bottle" file="meshes/robosuite/bottle.stl" scale="1.0017 1.0009 1"/>
  </asset>
  <worldbody>
    <body name="bottle">
      <geom name="bottle_0" type="mesh" mesh="robosuite_bottle" pos="0 0 0.064857" mass="0.35" friction="0.4 0.005 0.0001" condim="4" rgba="0.3 0.5 0.35 1"/>
    </body>
  </worldbody>
</mujoco>
