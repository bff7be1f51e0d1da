<!-- Office scissors, closed: 20 cm long; closed blades 95 mm long, 20 mm wide at the pivot,
     14 mm at the tip, 6 mm thick (two ~3 mm steel blades); two finger loops 55 x 40 mm (plastic,
     built from 8 mm bars), 10 mm thick; the pivot boss and the handles' shanks join the blades to
     the loops (24 mm wide, 8 mm thick: real scissors are one piece from tip to loops, so the camera
     sees one object, as in the paper). 0.09 kg. -->
<mujoco model="scissors">
  <worldbody>
    <body name="scissors">
      <geom name="blade_root" type="box" size="0.025 0.01 0.003" pos="0.035 0 0.003" rgba="0.45 0.46 0.5 1" mass="0.02" friction="0.4 0.005 0.0001"/>
      <geom name="blade_tip" type="box" size="0.0225 0.007 0.003" pos="0.0825 0 0.003" rgba="0.45 0.46 0.5 1" mass="0.012" friction="0.4 0.005 0.0001"/>
      <geom name="shank" type="box" size="0.012 0.012 0.004" pos="0.0 0 0.004" rgba="0.1 0.6 0.25 1" mass="0.012"/>
      <geom name="loop_l_out" type="box" size="0.0275 0.004 0.005" pos="-0.0375 0.036 0.005" rgba="0.1 0.6 0.25 1" mass="0.008"/>
      <geom name="loop_l_in" type="box" size="0.0275 0.004 0.005" pos="-0.0375 0.004 0.005" rgba="0.1 0.6 0.25 1" mass="0.008"/>
      <geom name="loop_l_end" type="box" size="0.004 0.02 0.005" pos="-0.065 0.02 0.005" rgba="0.1 0.6 0.25 1" mass="0.004"/>
      <geom name="loop_l_front" type="box" size="0.004 0.02 0.005" pos="-0.01 0.02 0.005" rgba="0.1 0.6 0.25 1" mass="0.004"/>
      <geom name="loop_r_out" type="box" size="0.0275 0.004 0.005" pos="-0.0375 -0.036 0.005" rgba="0.1 0.6 0.25 1" mass="0.008"/>
      <geom name="loop_r_in" type="box" size="0.0275 0.004 0.005" pos="-0.0375 -0.004 0.005" rgba="0.1 0.6 0.25 1" mass="0.008"/>
      <geom name="loop_r_end" type="box" size="0.004 0.02 0.005" pos="-0.065 -0.02 0.005" rgba="0.1 0.6 0.25 1" mass="0.004"/>
      <geom name="loop_r_front" type="box" size="0.004 0.02 0.005" pos="-0.01 -0.02 0.005" rgba="0.1 0.6 0.25 1" mass="0.004"/>
    </body>
  </worldbody>
</mujoco>
