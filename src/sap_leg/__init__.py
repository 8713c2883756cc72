"""SAP pneumatic leg: two-stage adaptive impedance control (Tzafestas, M'Sirdi, Manamani 1997) on ROS 2."""

__all__: list[str] = []
__version__ = "0.1.0"
