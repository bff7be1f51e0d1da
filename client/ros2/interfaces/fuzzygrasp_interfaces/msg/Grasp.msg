# One 7-D parallel-gripper grasp, in the frame of the enclosing GraspArray's header
# (the camera optical frame: x right, y down, z forward).
# Gripper axes: x = opening direction, y = along the plates, z = approach.

geometry_msgs/Pose pose   # metres; orientation as a unit quaternion
float64 width_m           # opening width, metres
float64 quality           # S(R), the antipodal score in [0, 1]; NaN when a rule failed before scoring
bool viable               # passed every rule (width, collision, quality, depth)
uint32 object_id          # which segmented object it grips
uint32 k                  # size of the Gaussian mixture it came from
GraspRect rect            # the grasping rectangle in the image, pixels
