<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Box of tea bags: 125 x 80 x 65 mm, 0.09 kg (typical: 40 tea bags + carton),
     paperboard, friction 0.45. Source: generated.
     Not graspable: 80 mm across its narrowest side, wider than the gripper's 70.8 mm opening. -->
<mujoco model="tea_box">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: 80 mm across its narrowest side, wider than the gripper's 70.8 mm opening"/>
  </custom>
  <worldbody>
    <body name="tea_box">
      <geom name="tea_box_0" type="box" size="0.0625 0.04 0.0325" pos="0 0 0.0325" mass="0.09" friction="0.45 0.005 0.0001" condim="4" rgba="0.55 0.2 0.45 1"/>
    </body>
  </worldbody>
</mujoco>
