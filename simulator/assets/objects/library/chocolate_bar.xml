<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Triangular chocolate bar, 100 g in its carton: 200 x 36 x 31.18 mm, 0.11 kg (100 g of chocolate + 10 g carton),
     paperboard, friction 0.45. Source: generated.
     Not graspable: its sides slope 30 degrees off vertical, so parallel fingers from above squeeze it upward (tan 30 = 0.58, more than the friction 0.5 the grasp check allows). -->
<mujoco model="chocolate_bar">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: its sides slope 30 degrees off vertical, so parallel fingers from above squeeze it upward (tan 30 = 0.58, more than the friction 0.5 the grasp check allows)"/>
  </custom>
  <asset>
    <mesh name="chocolate_bar" file="meshes/chocolate_bar.obj"/>
  </asset>
  <worldbody>
    <body name="chocolate_bar">
      <geom name="chocolate_bar_0" type="mesh" mesh="chocolate_bar" pos="0 0 0" mass="0.11" friction="0.45 0.005 0.0001" condim="4" rgba="0.95 0.85 0.35 1"/>
    </body>
  </worldbody>
</mujoco>
