<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Hex nut M20 (DIN 934), lying flat: 30 x 34.64 x 16 mm, 0.0544 kg (steel 7850 kg/m^3 x 6.9 cm^3),
     steel, friction 0.4. Source: generated.
     The 20 mm bore is hexagonal (six convex sides). -->
<mujoco model="hex_nut_m20">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <asset>
    <mesh name="hex_nut_m20_side" file="meshes/hex_nut_m20_side.obj"/>
  </asset>
  <worldbody>
    <body name="hex_nut_m20">
      <geom name="hex_nut_m20_0" type="mesh" mesh="hex_nut_m20_side" pos="0 0 0.008" mass="0.009064" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="hex_nut_m20_1" type="mesh" mesh="hex_nut_m20_side" pos="0 0 0.008" quat="0.866025 0 0 0.5" mass="0.009064" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="hex_nut_m20_2" type="mesh" mesh="hex_nut_m20_side" pos="0 0 0.008" quat="0.5 0 0 0.866025" mass="0.009064" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="hex_nut_m20_3" type="mesh" mesh="hex_nut_m20_side" pos="0 0 0.008" quat="0 0 0 1" mass="0.009064" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="hex_nut_m20_4" type="mesh" mesh="hex_nut_m20_side" pos="0 0 0.008" quat="0.5 0 0 -0.866025" mass="0.009064" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
      <geom name="hex_nut_m20_5" type="mesh" mesh="hex_nut_m20_side" pos="0 0 0.008" quat="0.866025 0 0 -0.5" mass="0.009064" friction="0.4 0.005 0.0001" condim="4" rgba="0.5 0.52 0.55 1"/>
    </body>
  </worldbody>
</mujoco>
