<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Bread roll: 60 x 50 x 48 mm, 0.0323 kg (bread 250 kg/m^3 x 129.2 cm^3),
     bread, friction 0.6. Source: robosuite 1.5.2 objects/meshes/bread.stl (MIT), scaled 1 x 1 x 0.8. -->
<mujoco model="bread_roll">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="robosuite_bread" file="meshes/robosuite/bread.stl" scale="1 1 0.8"/>
  </asset>
  <worldbody>
    <body name="bread_roll">
      <geom name="bread_roll_0" type="mesh" mesh="robosuite_bread" pos="0 0 0.023251" mass="0.032293" friction="0.6 0.005 0.0001" condim="4" rgba="0.75 0.5 0.25 1"/>
    </body>
  </worldbody>
</mujoco>
