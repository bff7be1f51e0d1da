<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Bar of soap: 85 x 55 x 25 mm, 0.1227 kg (soap 1050 kg/m^3 x 116.9 cm^3),
     soap, friction 0.5. Source: generated. -->
<mujoco model="soap_bar">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="soap_bar">
      <geom name="soap_bar_0" type="box" size="0.0425 0.0275 0.0125" pos="0 0 0.0125" mass="0.122719" friction="0.5 0.005 0.0001" condim="4" rgba="0.6 0.85 0.75 1"/>
    </body>
  </worldbody>
</mujoco>
