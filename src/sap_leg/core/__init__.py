"""Core maths of the SAP leg stack: pure Python + numpy/numba, no ROS import anywhere below here."""

__all__: list[str] = []
