<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Milk carton, 250 ml, full: 44.2 x 44.2 x 160 mm, 0.27 kg (typical: 250 ml of milk + 12 g carton),
     paperboard, friction 0.45. Source: robosuite 1.5.2 objects/meshes/milk.stl (MIT), scaled 1.0015 x 1.0015 x 1. -->
<mujoco model="milk_carton">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="robosuite_milk" file="meshes/robosuite/milk.stl" scale="1.0015 1.0015 1"/>
  </asset>
  <worldbody>
    <body name="milk_carton">
      <geom name="milk_carton_0" type="mesh" mesh="robosuite_milk" pos="0 0 0.067796" mass="0.27" friction="0.45 0.005 0.0001" condim="4" rgba="0.95 0.95 0.97 1"/>
    </body>
  </worldbody>
</mujoco>
