"""One schema for live graph and offline tools: the .msg files of msg_schemas/ registered in a rosbags
typestore next to the standard ROS 2 Jazzy types."""

from __future__ import annotations

from pathlib import Path

from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from sap_leg import resources

__all__ = ["PACKAGE", "msg_dir", "typestore"]

PACKAGE = "sap_leg_interfaces"


def msg_dir() -> Path:
    """The ``.msg`` files of sap_leg_interfaces (package data)."""
    return resources.msg_dir()


def typestore():  # noqa: ANN201 - rosbags Typestore
    """A ROS 2 Jazzy typestore with the sap_leg_interfaces messages registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), f"{PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store
