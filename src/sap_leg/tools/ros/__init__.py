"""Tools that talk to a running graph (rclpy): topic, param, replay, the Foxglove server, params files."""

__all__: list[str] = []
