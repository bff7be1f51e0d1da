<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Bar handle, 128 mm centres, standing on its legs: 160 x 12 x 42 mm, 0.0616 kg (aluminium 2700 kg/m^3 x 22.8 cm^3),
     aluminium, friction 0.45. Source: generated. -->
<mujoco model="drawer_handle">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="drawer_handle">
      <geom name="drawer_handle_0" type="cylinder" size="0.006 0.08" pos="0 0 0.036" quat="0.707107 0 0.707107 0" mass="0.048858" friction="0.45 0.005 0.0001" condim="4" rgba="0.75 0.76 0.78 1"/>
      <geom name="drawer_handle_1" type="cylinder" size="0.005 0.015" pos="-0.064 0 0.015" mass="0.006362" friction="0.45 0.005 0.0001" condim="4" rgba="0.75 0.76 0.78 1"/>
      <geom name="drawer_handle_2" type="cylinder" size="0.005 0.015" pos="0.064 0 0.015" mass="0.006362" friction="0.45 0.005 0.0001" condim="4" rgba="0.75 0.76 0.78 1"/>
    </body>
  </worldbody>
</mujoco>
