<!-- Claw hammer (small, 8 oz class): 28 cm wooden handle 26 x 20 mm, steel head 100 x 28 x 26 mm.
     0.40 kg (head 0.28 kg). -->
<mujoco model="hammer">
  <worldbody>
    <body name="hammer">
      <geom name="handle" type="box" size="0.14 0.013 0.01" pos="0 0 0.01" rgba="0.7 0.45 0.2 1" mass="0.12" friction="0.7 0.005 0.0001"/>
      <geom name="head" type="box" size="0.014 0.05 0.013" pos="0.15 0 0.013" rgba="0.25 0.25 0.3 1" mass="0.28" friction="0.45 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
