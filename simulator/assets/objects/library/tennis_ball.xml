<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Tennis ball: 67 x 67 x 67 mm, 0.058 kg (ITF rules: 56.0-59.4 g),
     felt, friction 0.6. Source: generated. -->
<mujoco model="tennis_ball">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="tennis_ball">
      <geom name="tennis_ball_0" type="sphere" size="0.0335" pos="0 0 0.0335" mass="0.058" friction="0.6 0.005 0.0003" condim="6" rgba="0.8 0.9 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
