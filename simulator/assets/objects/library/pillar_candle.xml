<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Pillar candle 50 x 75 mm: 50 x 50 x 75 mm, 0.1325 kg (paraffin 900 kg/m^3 x 147.3 cm^3),
     paraffin, friction 0.3. Source: generated. -->
<mujoco model="pillar_candle">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="pillar_candle">
      <geom name="pillar_candle_0" type="cylinder" size="0.025 0.0375" pos="0 0 0.0375" mass="0.132536" friction="0.3 0.005 0.0001" condim="4" rgba="0.95 0.9 0.8 1"/>
    </body>
  </worldbody>
</mujoco>
