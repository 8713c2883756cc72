"""rosbag2 files without ROS (rosbags): record and play (these two need rclpy), info, reindex, the trace of a recorded run."""

__all__: list[str] = []
