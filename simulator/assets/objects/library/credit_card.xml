<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Payment card, lying: 85.6 x 54 x 0.76 mm, 0.0048 kg (pvc 1380 kg/m^3 x 3.5 cm^3),
     pvc, friction 0.4. Source: generated.
     Not graspable: 0.76 mm thick; the finger tips cannot close on its edges from above. -->
<mujoco model="credit_card">
  <custom>
    <text name="fuzzygrasp:graspable" data="no: 0.76 mm thick; the finger tips cannot close on its edges from above"/>
  </custom>
  <worldbody>
    <body name="credit_card">
      <geom name="credit_card_0" type="box" size="0.0428 0.027 0.00038" pos="0 0 0.00038" mass="0.004848" friction="0.4 0.005 0.0001" condim="4" rgba="0.2 0.35 0.75 1"/>
    </body>
  </worldbody>
</mujoco>
