<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Food can, 400 g, full: 73 x 73 x 110 mm, 0.46 kg (typical: 400 g of food + 60 g tin-plate can),
     steel, friction 0.4. Source: generated.
     Not graspable: 73 mm across, wider than the gripper's 70.8 mm opening; a chord off its axis fits, but the tips would touch it on their edges only. -->
<mujoco model="food_can">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: 73 mm across, wider than the gripper's 70.8 mm opening; a chord off its axis fits, but the tips would touch it on their edges only"/>
  </custom>
  <worldbody>
    <body name="food_can">
      <geom name="food_can_0" type="cylinder" size="0.0365 0.055" pos="0 0 0.055" mass="0.46" friction="0.4 0.005 0.0001" condim="4" rgba="0.7 0.72 0.75 1"/>
    </body>
  </worldbody>
</mujoco>
