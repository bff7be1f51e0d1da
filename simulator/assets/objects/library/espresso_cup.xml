<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Espresso cup, porcelain: 85 x 62 x 58 mm, 0.1578 kg (porcelain 2400 kg/m^3 x 65.8 cm^3),
     porcelain, friction 0.5. Source: generated. -->
<mujoco model="espresso_cup">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="espresso_cup">
      <geom name="espresso_cup_0" type="cylinder" size="0.031 0.0025" pos="0 0 0.0025" mass="0.033634" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_1" type="box" size="0.0025 0.004122 0.0265" pos="0.0285 0 0.0315" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_2" type="box" size="0.0025 0.004122 0.0265" pos="0.027529 0.007376 0.0315" quat="0.991445 0 0 0.130526" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_3" type="box" size="0.0025 0.004122 0.0265" pos="0.024682 0.01425 0.0315" quat="0.965926 0 0 0.258819" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_4" type="box" size="0.0025 0.004122 0.0265" pos="0.020153 0.020153 0.0315" quat="0.92388 0 0 0.382683" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_5" type="box" size="0.0025 0.004122 0.0265" pos="0.01425 0.024682 0.0315" quat="0.866025 0 0 0.5" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_6" type="box" size="0.0025 0.004122 0.0265" pos="0.007376 0.027529 0.0315" quat="0.793353 0 0 0.608761" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_7" type="box" size="0.0025 0.004122 0.0265" pos="0 0.0285 0.0315" quat="0.707107 0 0 0.707107" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_8" type="box" size="0.0025 0.004122 0.0265" pos="-0.007376 0.027529 0.0315" quat="0.608761 0 0 0.793353" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_9" type="box" size="0.0025 0.004122 0.0265" pos="-0.01425 0.024682 0.0315" quat="0.5 0 0 0.866025" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_10" type="box" size="0.0025 0.004122 0.0265" pos="-0.020153 0.020153 0.0315" quat="0.382683 0 0 0.92388" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_11" type="box" size="0.0025 0.004122 0.0265" pos="-0.024682 0.01425 0.0315" quat="0.258819 0 0 0.965926" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_12" type="box" size="0.0025 0.004122 0.0265" pos="-0.027529 0.007376 0.0315" quat="0.130526 0 0 0.991445" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_13" type="box" size="0.0025 0.004122 0.0265" pos="-0.0285 0 0.0315" quat="0 0 0 1" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_14" type="box" size="0.0025 0.004122 0.0265" pos="-0.027529 -0.007376 0.0315" quat="0.130526 0 0 -0.991445" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_15" type="box" size="0.0025 0.004122 0.0265" pos="-0.024682 -0.01425 0.0315" quat="0.258819 0 0 -0.965926" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_16" type="box" size="0.0025 0.004122 0.0265" pos="-0.020153 -0.020153 0.0315" quat="0.382683 0 0 -0.92388" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_17" type="box" size="0.0025 0.004122 0.0265" pos="-0.01425 -0.024682 0.0315" quat="0.5 0 0 -0.866025" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_18" type="box" size="0.0025 0.004122 0.0265" pos="-0.007376 -0.027529 0.0315" quat="0.608761 0 0 -0.793353" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_19" type="box" size="0.0025 0.004122 0.0265" pos="0 -0.0285 0.0315" quat="0.707107 0 0 -0.707107" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_20" type="box" size="0.0025 0.004122 0.0265" pos="0.007376 -0.027529 0.0315" quat="0.793353 0 0 -0.608761" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_21" type="box" size="0.0025 0.004122 0.0265" pos="0.01425 -0.024682 0.0315" quat="0.866025 0 0 -0.5" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_22" type="box" size="0.0025 0.004122 0.0265" pos="0.020153 -0.020153 0.0315" quat="0.92388 0 0 -0.382683" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_23" type="box" size="0.0025 0.004122 0.0265" pos="0.024682 -0.01425 0.0315" quat="0.965926 0 0 -0.258819" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_24" type="box" size="0.0025 0.004122 0.0265" pos="0.027529 -0.007376 0.0315" quat="0.991445 0 0 -0.130526" mass="0.004868" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_25" type="box" size="0.009 0.004 0.003" pos="0.039 0 0.018" mass="0.001925" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_26" type="box" size="0.009 0.004 0.003" pos="0.039 0 0.045" mass="0.001925" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
      <geom name="espresso_cup_27" type="box" size="0.003 0.004 0.0165" pos="0.051 0 0.0315" mass="0.003529" friction="0.5 0.005 0.0001" condim="4" rgba="0.95 0.95 0.93 1"/>
    </body>
  </worldbody>
</mujoco>
