<!--
  Table in front of the Baxter, in the base frame: top surface at z = TABLE_TOP_Z = -0.18 m,
  spanning x in [0.40, 1.10], y in [-0.45, 0.55]. Matte light-grey top (an easy background for
  Eq. 2-3 colour/depth subtraction, like the paper's plain table). Friction 0.6 (laminate).
-->
<mujoco>
  <asset>
    <material name="table_top_mat" rgba="0.78 0.76 0.72 1" specular="0.05" shininess="0.05"/>
    <material name="table_leg_mat" rgba="0.35 0.3 0.25 1"/>
  </asset>
  <worldbody>
    <body name="table" pos="0.75 0.05 -0.2">
      <geom name="table_top" type="box" size="0.35 0.5 0.02" material="table_top_mat" friction="0.6 0.005 0.0001"/>
      <geom name="table_leg_1" type="box" pos="0.31 0.46 -0.375" size="0.025 0.025 0.355" material="table_leg_mat"/>
      <geom name="table_leg_2" type="box" pos="-0.31 0.46 -0.375" size="0.025 0.025 0.355" material="table_leg_mat"/>
      <geom name="table_leg_3" type="box" pos="0.31 -0.46 -0.375" size="0.025 0.025 0.355" material="table_leg_mat"/>
      <geom name="table_leg_4" type="box" pos="-0.31 -0.46 -0.375" size="0.025 0.025 0.355" material="table_leg_mat"/>
      <site name="workspace_center" pos="-0.07 0.12 0.02" size="0.005" rgba="0 1 0 0" group="3"/>
    </body>
  </worldbody>
</mujoco>
