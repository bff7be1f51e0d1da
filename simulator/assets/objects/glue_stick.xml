<!-- Glue stick (Pritt 22 g class): 95 mm x 24 mm dia. body + cap lying on its side;
     a thin flat keel stands for the cap's clip and keeps it from rolling. 0.03 kg. -->
<mujoco model="glue_stick">
  <worldbody>
    <body name="glue_stick">
      <geom name="body" type="cylinder" size="0.012 0.0475" pos="0 0 0.012" euler="0 90 0" rgba="0.95 0.8 0.1 1" mass="0.028" friction="0.7 0.005 0.0001"/>
      <geom name="keel" type="box" size="0.04 0.006 0.003" pos="0 0 0.003" rgba="0.95 0.8 0.1 1" mass="0.002"/>
    </body>
  </worldbody>
</mujoco>
