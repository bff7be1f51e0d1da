# The grasps planned for one RGB-D frame, ranked: viable first, each group by S(R) descending.
# header: the colour image's stamp and frame_id.

std_msgs/Header header
Grasp[] grasps
string message            # the planner's note (empty when it has none)
# Which camera frame this answers, and what was dropped before it (topics only; 0 in a service reply):
uint64 frame_sequence     # the colour image's publication sequence number (rmw MessageInfo)
uint32 frames_dropped     # frames paired since the previous GraspArray that got none (stale or refused)
