# The grasps planned for one RGB-D frame, ranked: viable first, each group by S(R) descending.
# header: the colour image's stamp and frame_id.

std_msgs/Header header
Grasp[] grasps
string message            # the planner's note (empty when it has none)
