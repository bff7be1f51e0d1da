<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Cereal box, single portion: 100 x 30 x 150 mm, 0.05 kg (typical: 35 g of cereal + 15 g carton),
     paperboard, friction 0.45. Source: robosuite 1.5.2 objects/meshes/cereal.stl (MIT), scaled 1 x 1 x 1. -->
<mujoco model="cereal_box">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="robosuite_cereal" file="meshes/robosuite/cereal.stl"/>
  </asset>
  <worldbody>
    <body name="cereal_box">
      <geom name="cereal_box_0" type="mesh" mesh="robosuite_cereal" pos="0 -0.000004 0.074962" mass="0.05" friction="0.45 0.005 0.0001" condim="4" rgba="0.95 0.75 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
