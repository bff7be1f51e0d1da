<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Golf ball: 42.7 x 42.7 x 42.7 mm, 0.0459 kg (R&A rules: at most 45.93 g),
     ionomer, friction 0.4. Source: generated. -->
<mujoco model="golf_ball">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="golf_ball">
      <geom name="golf_ball_0" type="sphere" size="0.02135" pos="0 0 0.02135" mass="0.0459" friction="0.4 0.005 0.0003" condim="6" rgba="0.97 0.97 0.97 1"/>
    </body>
  </worldbody>
</mujoco>
