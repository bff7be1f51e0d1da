<!--
  Fixed Kinect-like RGB-D camera (Kinect v1: 640x480, field of view ~57 x 43 deg) mounted above
  Baxter's head, looking down at the table workspace centre (0.68, 0.17, -0.18) from
  (0.25, 0.00, 0.85) in the base frame (above and in front of the head screen), 1.13 m away (inside the Kinect's 0.8-4 m range).
  fovy = 44 deg with square pixels gives a 56.6 deg horizontal field of view at 4:3.
  xyaxes = camera x (image right) and y (image up) in the base frame; MuJoCo cameras look along -z.
  The optical frame used on the wire (x right, y down, z forward) is this frame rotated 180 deg
  about x (simulator/camera.py).
-->
<mujoco>
  <worldbody>
    <camera name="kinect" mode="fixed" pos="0.25 0.0 0.85"
            xyaxes="0.3677 -0.93 0 0.8484 0.3354 0.4095" fovy="44"/>
  </worldbody>
</mujoco>
