<!-- Desk stapler: 150 x 36 mm base plate, closed arm on top; 50 mm high. 0.2 kg (steel + plastic). -->
<mujoco model="stapler">
  <worldbody>
    <body name="stapler">
      <geom name="base" type="box" size="0.075 0.018 0.008" pos="0 0 0.008" rgba="0.1 0.1 0.12 1" mass="0.11" friction="0.6 0.005 0.0001"/>
      <geom name="arm" type="box" size="0.07 0.016 0.017" pos="0.004 0 0.033" rgba="0.8 0.1 0.15 1" mass="0.09" friction="0.6 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
