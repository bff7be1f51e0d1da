<!-- Combination pliers, closed: 18 cm long; jaws/head 60 x 20 mm steel, two plastic-dipped handles
     diverging to 45 mm at their ends; 14 mm thick. 0.22 kg. -->
<mujoco model="pliers">
  <worldbody>
    <body name="pliers">
      <geom name="jaws" type="box" size="0.03 0.01 0.007" pos="0.06 0 0.007" rgba="0.55 0.55 0.6 1" mass="0.1" friction="0.45 0.005 0.0001"/>
      <geom name="handle_l" type="box" size="0.06 0.008 0.007" pos="-0.03 0.012 0.007" euler="0 0 -6" rgba="0.1 0.35 0.8 1" mass="0.06" friction="0.8 0.005 0.0001"/>
      <geom name="handle_r" type="box" size="0.06 0.008 0.007" pos="-0.03 -0.012 0.007" euler="0 0 6" rgba="0.1 0.35 0.8 1" mass="0.06" friction="0.8 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
