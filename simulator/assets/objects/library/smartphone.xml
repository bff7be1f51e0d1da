<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Smartphone, lying flat: 147 x 71.5 x 7.8 mm, 0.172 kg (typical 6.1-inch phone),
     glass, friction 0.4. Source: generated.
     Not graspable: 71.5 mm across its narrowest side, wider than the gripper's 70.8 mm opening. -->
<mujoco model="smartphone">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: 71.5 mm across its narrowest side, wider than the gripper's 70.8 mm opening"/>
  </custom>
  <worldbody>
    <body name="smartphone">
      <geom name="smartphone_0" type="box" size="0.0735 0.03575 0.0039" pos="0 0 0.0039" mass="0.172" friction="0.4 0.005 0.0001" condim="4" rgba="0.12 0.12 0.14 1"/>
    </body>
  </worldbody>
</mujoco>
