# A grasping rectangle in image pixels (the paper's R): centre, rotation, size.
# The plates close along the rectangle's width.

float64 center_x_px   # column of the centre, pixels
float64 center_y_px   # row of the centre, pixels
float64 angle_rad     # rotation of the width axis from +x (right) towards +y (down)
float64 width_px      # extent along the closing direction, pixels
float64 height_px     # extent along the plates, pixels
