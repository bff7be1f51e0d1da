<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Soda can, 330 ml, full: 66 x 66 x 115 mm, 0.345 kg (typical: 330 ml of drink + 13 g can),
     aluminium, friction 0.45. Source: robosuite 1.5.2 objects/meshes/can.stl (MIT), scaled 1.32 x 1.32 x 1.4375. -->
<mujoco model="soda_can">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="robosuite_can" file="meshes/robosuite/can.stl" scale="1.32 1.32 1.4375"/>
  </asset>
  <worldbody>
    <body name="soda_can">
      <geom name="soda_can_0" type="mesh" mesh="robosuite_can" pos="-0.000021 0.00012 0.057926" mass="0.345" friction="0.45 0.005 0.0001" condim="4" rgba="0.8 0.1 0.12 1"/>
    </body>
  </worldbody>
</mujoco>
