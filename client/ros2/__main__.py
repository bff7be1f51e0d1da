"""``python -m fuzzygrasp.client.ros2``: the grasp-ros2 command."""

import sys

from fuzzygrasp.client.ros2.cli import main

sys.exit(main())
