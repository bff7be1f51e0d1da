<!-- Flat-blade screwdriver: 10 cm x 28 mm handle (ABS, hexagonal flats approximated by a cylinder
     with a flat-bottomed box keel so it does not roll), 10 cm x 6 mm steel shaft. 0.075 kg. -->
<mujoco model="screwdriver">
  <worldbody>
    <body name="screwdriver">
      <geom name="handle" type="cylinder" size="0.014 0.05" pos="-0.05 0 0.014" euler="0 90 0" rgba="0.85 0.15 0.1 1" mass="0.045" friction="0.8 0.005 0.0001"/>
      <geom name="handle_keel" type="box" size="0.05 0.008 0.004" pos="-0.05 0 0.004" rgba="0.85 0.15 0.1 1" mass="0.005"/>
      <geom name="shaft" type="cylinder" size="0.003 0.05" pos="0.05 0 0.014" euler="0 90 0" rgba="0.7 0.7 0.72 1" mass="0.025" friction="0.5 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
