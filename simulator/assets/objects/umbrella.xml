<!-- Folded compact umbrella: 24 cm x 40 mm dia. (slim) canopy bundle + 6 cm x 30 mm handle, lying down;
     a flat strap keel (its closing strap) stops it rolling. 0.30 kg. -->
<mujoco model="umbrella">
  <worldbody>
    <body name="umbrella">
      <geom name="canopy" type="cylinder" size="0.02 0.12" pos="0.03 0 0.02" euler="0 90 0" rgba="0.2 0.5 0.85 1" mass="0.22" friction="0.8 0.005 0.0001"/>
      <geom name="handle" type="cylinder" size="0.015 0.03" pos="-0.12 0 0.02" euler="0 90 0" rgba="0.1 0.1 0.1 1" mass="0.07" friction="0.9 0.005 0.0001"/>
      <geom name="keel" type="box" size="0.1 0.01 0.004" pos="0.03 0 0.004" rgba="0.2 0.5 0.85 1" mass="0.01"/>
    </body>
  </worldbody>
</mujoco>
