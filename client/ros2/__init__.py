"""grasp-ros2: ROS 2 robots get grasps over Zenoh, speaking rmw_zenoh's wire format, with no ROS install.

``grasp-ros2 --connect tcp/127.0.0.1:7447`` joins the robot's ROS 2 domain through its router
(rmw_zenohd), subscribes to the camera's colour, aligned depth and camera info, plans each newest
frame through the planning service (the SDK), and publishes ``/grasps``
(``fuzzygrasp_interfaces/msg/GraspArray``), ``/grasps/poses`` (``geometry_msgs/msg/PoseArray``) and
``/grasps/markers`` (``visualization_msgs/msg/MarkerArray``); it also serves ``/plan_grasps``
(``fuzzygrasp_interfaces/srv/PlanGrasps``). The interface package a robot builds with colcon ships
under ``interfaces/fuzzygrasp_interfaces``. Modules: :mod:`.types` (CDR, type hashes), :mod:`.wire`
(rmw_zenoh's keys, attachments, tokens), :mod:`.rmw` (a node over zenoh), :mod:`.convert` (messages
<-> SDK types), :mod:`.pairing`, :mod:`.node`, :mod:`.cli`, :mod:`.preview` (the markers drawn
without RViz). Needs ``rosbags``, ``xxhash`` and ``eclipse-zenoh``; importing this package imports
none of them.
"""
