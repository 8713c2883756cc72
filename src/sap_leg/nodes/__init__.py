"""rclpy adapters: one node per block of the paper's Fig. 6. They convert messages and call core."""

__all__: list[str] = []
