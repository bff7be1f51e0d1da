<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Banana, lying on its side: 189.6 x 66.2 x 34 mm, 0.1686 kg (fruit 950 kg/m^3 x 177.5 cm^3),
     fruit, friction 0.5. Source: generated. -->
<mujoco model="banana">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="banana">
      <geom name="banana_0" type="capsule" size="0.017 0.02146" pos="-0.059938 0.004187 0.017" quat="0.676659 0.205262 0.676659 -0.205262" mass="0.042146" friction="0.5 0.005 0.0003" condim="6" rgba="0.95 0.85 0.15 1"/>
      <geom name="banana_1" type="capsule" size="0.017 0.02146" pos="-0.021048 -0.011923 0.017" quat="0.703702 0.069309 0.703702 -0.069309" mass="0.042146" friction="0.5 0.005 0.0003" condim="6" rgba="0.95 0.85 0.15 1"/>
      <geom name="banana_2" type="capsule" size="0.017 0.02146" pos="0.021048 -0.011923 0.017" quat="0.703702 -0.069309 0.703702 0.069309" mass="0.042146" friction="0.5 0.005 0.0003" condim="6" rgba="0.95 0.85 0.15 1"/>
      <geom name="banana_3" type="capsule" size="0.017 0.02146" pos="0.059938 0.004187 0.017" quat="0.676659 -0.205262 0.676659 0.205262" mass="0.042146" friction="0.5 0.005 0.0003" condim="6" rgba="0.95 0.85 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
