<!-- Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):
     edit the catalogue, not this file.
     Deck of playing cards in its box, lying: 88 x 63 x 19 mm, 0.1 kg (typical: 52 cards x 1.8 g + box),
     paperboard, friction 0.45. Source: generated. -->
<mujoco model="deck_of_cards">
  <custom>
    <text name="fuzzygrasp:graspable" data="yes"/>
  </custom>
  <worldbody>
    <body name="deck_of_cards">
      <geom name="deck_of_cards_0" type="box" size="0.044 0.0315 0.0095" pos="0 0 0.0095" mass="0.1" friction="0.45 0.005 0.0001" condim="4" rgba="0.15 0.25 0.7 1"/>
    </body>
  </worldbody>
</mujoco>
