<!-- Computer mouse: 100 x 48 mm footprint (a compact mouse), 33 mm high (ellipsoidal shell on a small flat foot). 0.085 kg. -->
<mujoco model="mouse">
  <worldbody>
    <body name="mouse">
      <geom name="base" type="box" size="0.04 0.018 0.003" pos="0 0 0.003" rgba="0.15 0.2 0.55 1" mass="0.02" friction="0.7 0.005 0.0001"/>
      <geom name="shell" type="ellipsoid" size="0.05 0.024 0.0165" pos="0 0 0.0165" rgba="0.15 0.2 0.55 1" mass="0.065" friction="0.7 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
