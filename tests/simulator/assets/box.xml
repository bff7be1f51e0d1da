<!-- Test object: a 4 x 6 x 5 cm wooden box, 0.1 kg. -->
<mujoco model="box">
  <worldbody>
    <body name="box">
      <geom name="box" type="box" size="0.02 0.03 0.025" pos="0 0 0.025" rgba="0.2 0.6 0.3 1" mass="0.1" friction="0.6 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
