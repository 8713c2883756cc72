"""rosbag2 files with rosbags: info, reindex and the trace of a recorded run without ROS; record and play
(these two need rclpy)."""

__all__: list[str] = []
