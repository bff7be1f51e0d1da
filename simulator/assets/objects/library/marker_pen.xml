<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Whiteboard marker, lying: 138 x 18 x 18 mm, 0.016 kg (typical (hollow body, ink)),
     polypropylene, friction 0.35. Source: generated. -->
<mujoco model="marker_pen">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="marker_pen">
      <geom name="marker_pen_0" type="cylinder" size="0.009 0.069" pos="0 0 0.009" quat="0.707107 0 0.707107 0" mass="0.016" friction="0.35 0.005 0.0003" condim="6" rgba="0.15 0.3 0.8 1"/>
    </body>
  </worldbody>
</mujoco>
