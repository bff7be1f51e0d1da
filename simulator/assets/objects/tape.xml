<!-- Roll of packing tape lying flat: outer diameter 100 mm, inner (core) 72 mm, 25 mm wide.
     The ring is 24 box segments (a mesh would collide as its convex hull, a solid disc). 0.12 kg. -->
<mujoco model="tape">
  <worldbody>
    <body name="tape">
      <geom name="seg00" type="box" size="0.0070 0.0059 0.0125" pos="0.04300 0.00000 0.0125" euler="0 0 0.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg01" type="box" size="0.0070 0.0059 0.0125" pos="0.04153 0.01113 0.0125" euler="0 0 15.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg02" type="box" size="0.0070 0.0059 0.0125" pos="0.03724 0.02150 0.0125" euler="0 0 30.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg03" type="box" size="0.0070 0.0059 0.0125" pos="0.03041 0.03041 0.0125" euler="0 0 45.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg04" type="box" size="0.0070 0.0059 0.0125" pos="0.02150 0.03724 0.0125" euler="0 0 60.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg05" type="box" size="0.0070 0.0059 0.0125" pos="0.01113 0.04153 0.0125" euler="0 0 75.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg06" type="box" size="0.0070 0.0059 0.0125" pos="0.00000 0.04300 0.0125" euler="0 0 90.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg07" type="box" size="0.0070 0.0059 0.0125" pos="-0.01113 0.04153 0.0125" euler="0 0 105.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg08" type="box" size="0.0070 0.0059 0.0125" pos="-0.02150 0.03724 0.0125" euler="0 0 120.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg09" type="box" size="0.0070 0.0059 0.0125" pos="-0.03041 0.03041 0.0125" euler="0 0 135.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg10" type="box" size="0.0070 0.0059 0.0125" pos="-0.03724 0.02150 0.0125" euler="0 0 150.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg11" type="box" size="0.0070 0.0059 0.0125" pos="-0.04153 0.01113 0.0125" euler="0 0 165.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg12" type="box" size="0.0070 0.0059 0.0125" pos="-0.04300 0.00000 0.0125" euler="0 0 180.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg13" type="box" size="0.0070 0.0059 0.0125" pos="-0.04153 -0.01113 0.0125" euler="0 0 195.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg14" type="box" size="0.0070 0.0059 0.0125" pos="-0.03724 -0.02150 0.0125" euler="0 0 210.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg15" type="box" size="0.0070 0.0059 0.0125" pos="-0.03041 -0.03041 0.0125" euler="0 0 225.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg16" type="box" size="0.0070 0.0059 0.0125" pos="-0.02150 -0.03724 0.0125" euler="0 0 240.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg17" type="box" size="0.0070 0.0059 0.0125" pos="-0.01113 -0.04153 0.0125" euler="0 0 255.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg18" type="box" size="0.0070 0.0059 0.0125" pos="-0.00000 -0.04300 0.0125" euler="0 0 270.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg19" type="box" size="0.0070 0.0059 0.0125" pos="0.01113 -0.04153 0.0125" euler="0 0 285.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg20" type="box" size="0.0070 0.0059 0.0125" pos="0.02150 -0.03724 0.0125" euler="0 0 300.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg21" type="box" size="0.0070 0.0059 0.0125" pos="0.03041 -0.03041 0.0125" euler="0 0 315.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg22" type="box" size="0.0070 0.0059 0.0125" pos="0.03724 -0.02150 0.0125" euler="0 0 330.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
      <geom name="seg23" type="box" size="0.0070 0.0059 0.0125" pos="0.04153 -0.01113 0.0125" euler="0 0 345.00" rgba="0.9 0.55 0.1 1" mass="0.00500" friction="0.8 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
