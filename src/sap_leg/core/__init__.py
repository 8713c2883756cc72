"""Core maths of the SAP leg stack: pure Python + numpy/numba, no ROS import anywhere below here."""

from pathlib import Path

from sap_leg.core import kernel_cache

__all__: list[str] = []

kernel_cache.refresh(Path(__file__).parent)  # before any kernel module loads its cache: see kernel_cache
