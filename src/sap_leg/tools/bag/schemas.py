"""One schema for live graph and offline tools: the .msg files of msg_schemas/ registered in a rosbags
typestore next to the standard ROS 2 Jazzy types."""

from __future__ import annotations

from pathlib import Path

from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.interfaces.typing import Typesdict

from sap_leg import resources

__all__ = ["PACKAGE", "msg_dir", "typestore", "typestore_of"]

PACKAGE = "sap_leg_interfaces"


def msg_dir() -> Path:
    """The ``.msg`` files of sap_leg_interfaces (package data)."""
    return resources.msg_dir()


def _our_types() -> Typesdict:
    types: Typesdict = {}
    for path in sorted(msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), f"{PACKAGE}/msg/{path.stem}"))
    return types


def typestore():  # noqa: ANN201 - rosbags Typestore
    """A ROS 2 Jazzy typestore with the sap_leg_interfaces messages registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(_our_types())
    return store


def typestore_of(connections: object):  # noqa: ANN201 - rosbags Typestore
    """:func:`typestore` for reading a bag: a sap_leg_interfaces type the bag defines (its ``connections``,
    rosbags', each with the definition its recorder stored) is read by the bag's own definition, so a
    recording of an earlier version of the package decodes as it was written (ActuatorState before it
    carried the joint velocities, say)."""
    types = _our_types()
    for connection in connections:  # type: ignore[attr-defined]
        data = getattr(getattr(connection, "msgdef", None), "data", "")
        if connection.msgtype.startswith(f"{PACKAGE}/") and data:
            bag_types = get_types_from_msg(data, connection.msgtype)
            types.update({name: t for name, t in bag_types.items() if name.startswith(f"{PACKAGE}/")})
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(types)
    return store
