<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Coffee mug, stoneware: 114 x 80 x 90 mm, 0.3687 kg (stoneware 2300 kg/m^3 x 160.3 cm^3),
     stoneware, friction 0.5. Source: generated. -->
<mujoco model="coffee_mug">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="coffee_mug">
      <geom name="coffee_mug_0" type="cylinder" size="0.04 0.003" pos="0 0 0.003" mass="0.064631" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_1" type="box" size="0.003 0.005319 0.042" pos="0.037 0 0.048" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_2" type="box" size="0.003 0.005319 0.042" pos="0.035739 0.009576 0.048" quat="0.991445 0 0 0.130526" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_3" type="box" size="0.003 0.005319 0.042" pos="0.032043 0.0185 0.048" quat="0.965926 0 0 0.258819" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_4" type="box" size="0.003 0.005319 0.042" pos="0.026163 0.026163 0.048" quat="0.92388 0 0 0.382683" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_5" type="box" size="0.003 0.005319 0.042" pos="0.0185 0.032043 0.048" quat="0.866025 0 0 0.5" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_6" type="box" size="0.003 0.005319 0.042" pos="0.009576 0.035739 0.048" quat="0.793353 0 0 0.608761" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_7" type="box" size="0.003 0.005319 0.042" pos="0 0.037 0.048" quat="0.707107 0 0 0.707107" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_8" type="box" size="0.003 0.005319 0.042" pos="-0.009576 0.035739 0.048" quat="0.608761 0 0 0.793353" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_9" type="box" size="0.003 0.005319 0.042" pos="-0.0185 0.032043 0.048" quat="0.5 0 0 0.866025" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_10" type="box" size="0.003 0.005319 0.042" pos="-0.026163 0.026163 0.048" quat="0.382683 0 0 0.92388" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_11" type="box" size="0.003 0.005319 0.042" pos="-0.032043 0.0185 0.048" quat="0.258819 0 0 0.965926" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_12" type="box" size="0.003 0.005319 0.042" pos="-0.035739 0.009576 0.048" quat="0.130526 0 0 0.991445" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_13" type="box" size="0.003 0.005319 0.042" pos="-0.037 0 0.048" quat="0 0 0 1" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_14" type="box" size="0.003 0.005319 0.042" pos="-0.035739 -0.009576 0.048" quat="0.130526 0 0 -0.991445" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_15" type="box" size="0.003 0.005319 0.042" pos="-0.032043 -0.0185 0.048" quat="0.258819 0 0 -0.965926" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_16" type="box" size="0.003 0.005319 0.042" pos="-0.026163 -0.026163 0.048" quat="0.382683 0 0 -0.92388" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_17" type="box" size="0.003 0.005319 0.042" pos="-0.0185 -0.032043 0.048" quat="0.5 0 0 -0.866025" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_18" type="box" size="0.003 0.005319 0.042" pos="-0.009576 -0.035739 0.048" quat="0.608761 0 0 -0.793353" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_19" type="box" size="0.003 0.005319 0.042" pos="0 -0.037 0.048" quat="0.707107 0 0 -0.707107" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_20" type="box" size="0.003 0.005319 0.042" pos="0.009576 -0.035739 0.048" quat="0.793353 0 0 -0.608761" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_21" type="box" size="0.003 0.005319 0.042" pos="0.0185 -0.032043 0.048" quat="0.866025 0 0 -0.5" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_22" type="box" size="0.003 0.005319 0.042" pos="0.026163 -0.026163 0.048" quat="0.92388 0 0 -0.382683" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_23" type="box" size="0.003 0.005319 0.042" pos="0.032043 -0.0185 0.048" quat="0.965926 0 0 -0.258819" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_24" type="box" size="0.003 0.005319 0.042" pos="0.035739 -0.009576 0.048" quat="0.991445 0 0 -0.130526" mass="0.011489" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_25" type="box" size="0.0125 0.006 0.005" pos="0.0515 0 0.023" mass="0.006429" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_26" type="box" size="0.0125 0.006 0.005" pos="0.0515 0 0.073" mass="0.006429" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
      <geom name="coffee_mug_27" type="box" size="0.005 0.006 0.03" pos="0.069 0 0.048" mass="0.01543" friction="0.5 0.005 0.0001" condim="4" rgba="0.3 0.45 0.65 1"/>
    </body>
  </worldbody>
</mujoco>
