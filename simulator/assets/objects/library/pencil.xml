<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Hexagonal pencil, lying on a face: 175 x 8.66 x 7.5 mm, 0.006 kg (typical: cedar, graphite core and paint),
     cedar, friction 0.45. Source: generated.
     Not graspable: lying, it is widest at an edge 3.75 mm up, less than the 2.5 mm of contact the check wants above tips 2 mm over the table. -->
<mujoco model="pencil">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: lying, it is widest at an edge 3.75 mm up, less than the 2.5 mm of contact the check wants above tips 2 mm over the table"/>
  </custom>
  <asset>
    <mesh name="pencil" file="meshes/pencil.obj"/>
  </asset>
  <worldbody>
    <body name="pencil">
      <geom name="pencil_0" type="mesh" mesh="pencil" pos="0 0 0.00375" mass="0.006" friction="0.45 0.005 0.0001" condim="4" rgba="0.95 0.75 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
