"""The 1 kHz path's subscriptions: taken as bytes by the node's own thread, outside any executor.

An executor wakes a Python callback for every message; the graph's blocks need far fewer wake-ups (the
controller runs on every third sample, the valve loop needs two messages of each tick at once). So each
node's data subscriptions are rcl subscriptions of the node that no executor sees (they are made with
``_rclpy.Subscription``, as ``rclpy.wait_for_message`` does, and never enter ``Node.subscriptions``):
the node's thread waits on the ones that can complete its next tick (an rcl wait set, which releases the
GIL) and takes every pending message of every subscription in one go: the CDR bytes, the receive time
and the gid of the writer that sent it. rclpy 7.1.6's ``take_message`` gives no publisher gid, so the
take is rcl's own ``rcl_take_serialized_message`` through ctypes (the rcl, rmw and rcutils structures
of Jazzy, below; a take costs ~6 us here against rclpy's ~3 us). The node's parameter services and
/diagnostics timer stay on an executor in a second thread.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Iterable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.type_support import check_is_valid_msg_type

__all__ = ["TakeSubscriptions", "raw_sender"]

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
"""rcl/types.h: nothing to take."""
GID_SIZE = 16
"""RMW_GID_STORAGE_SIZE of Jazzy's rmw/types.h (bytes)."""


class _Allocator(ctypes.Structure):  # rcutils/allocator.h rcutils_allocator_t
    _fields_ = [
        ("allocate", ctypes.c_void_p),
        ("deallocate", ctypes.c_void_p),
        ("reallocate", ctypes.c_void_p),
        ("zero_allocate", ctypes.c_void_p),
        ("state", ctypes.c_void_p),
    ]


class _Uint8Array(ctypes.Structure):  # rcutils/types/uint8_array.h = rcl_serialized_message_t
    _fields_ = [
        ("buffer", ctypes.c_void_p),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", _Allocator),
    ]


class _Gid(ctypes.Structure):  # rmw/types.h rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):  # rmw/types.h rmw_message_info_t
    _fields_ = [
        ("source_timestamp", ctypes.c_int64),
        ("received_timestamp", ctypes.c_int64),
        ("publication_sequence_number", ctypes.c_uint64),
        ("reception_sequence_number", ctypes.c_uint64),
        ("publisher_gid", _Gid),
        ("from_intra_process", ctypes.c_bool),
    ]


class _RclTake:
    """``rcl_take_serialized_message`` into one growing buffer (rclpy has loaded librcl already). Called
    holding the GIL (PyDLL): a take is a few microseconds, and releasing the GIL for each would let the
    services thread in mid-drain."""

    def __init__(self) -> None:
        rcl, rcutils = ctypes.PyDLL("librcl.so"), ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [
            ctypes.POINTER(_Uint8Array),
            ctypes.c_size_t,
            ctypes.POINTER(_Allocator),
        ]
        rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Uint8Array)]
        self._fini = rcutils.rcutils_uint8_array_fini
        self._take = rcl.rcl_take_serialized_message
        self._take.argtypes = [
            ctypes.c_void_p,
            ctypes.POINTER(_Uint8Array),
            ctypes.POINTER(_MessageInfo),
            ctypes.c_void_p,
        ]
        self._allocator = rcutils.rcutils_get_default_allocator()
        self._array = _Uint8Array()
        if (
            rcutils.rcutils_uint8_array_init(ctypes.byref(self._array), 1024, ctypes.byref(self._allocator))
            != RCL_RET_OK
        ):
            raise MemoryError("rcutils_uint8_array_init failed")
        self._info = _MessageInfo()
        self._array_ref, self._info_ref = ctypes.byref(self._array), ctypes.byref(self._info)

    def take(self, subscription: int) -> tuple[bytes, int, bytes] | None:
        """(CDR bytes, received_timestamp ns on the system clock, publisher gid) of the next message of
        the rcl subscription at address ``subscription``, or None."""
        ret = self._take(subscription, self._array_ref, self._info_ref, None)
        if ret != RCL_RET_OK:
            if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                return None
            raise RuntimeError(f"rcl_take_serialized_message returned {ret}")
        info = self._info
        return (
            ctypes.string_at(self._array.buffer, self._array.buffer_length),
            info.received_timestamp,
            bytes(info.publisher_gid.data),
        )

    def destroy(self) -> None:
        self._fini(self._array_ref)


class TakeSubscriptions:
    """Raw subscriptions of ``node`` to ``topics`` (relative name -> message class), taken by hand.

    ``wait(topics, timeout_s)`` blocks until one of ``topics`` has a message, SIGINT/SIGTERM arrives or
    the timeout passes; ``drain()`` takes every pending message of every topic.
    """

    def __init__(self, node: Node, topics: dict[str, Any], qos: QoSProfile) -> None:
        self.node = node
        self.types = dict(topics)
        self.handles: dict[str, Any] = {}
        for topic, msg_type in topics.items():
            check_is_valid_msg_type(msg_type)  # imports the type support
            with node.handle:
                self.handles[topic] = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self._take = _RclTake()
        self._signals = SignalHandlerGuardCondition(context=node.context)
        self._wait_set = _rclpy.WaitSet(len(self.handles), 1, 0, 0, 0, 0, node.context.handle)
        self.taken = 0

    def wait(self, topics: Iterable[str], timeout_s: float) -> None:
        """Block until a message of one of ``topics`` is there, a signal came, or ``timeout_s`` passed."""
        ws = self._wait_set
        ws.clear_entities()
        for topic in topics:
            ws.add_subscription(self.handles[topic])
        ws.add_guard_condition(self._signals.handle)
        ws.wait(max(0, int(timeout_s * 1e9)))

    def drain(self) -> list[tuple[str, bytes, float, bytes]]:
        """Every pending message: (topic, CDR bytes, arrival time on this process's monotonic clock (s),
        gid of the writer that sent it).

        The arrival time is the middleware's receive time (``received_timestamp``, system clock), so a
        message taken late still counts from when it came."""
        out = []
        offset_ns = time.time_ns() - time.monotonic_ns()
        take = self._take.take
        for topic, handle in self.handles.items():
            address = handle.pointer
            while (taken := take(address)) is not None:
                out.append((topic, taken[0], (taken[1] - offset_ns) * 1e-9, taken[2]))
        self.taken += len(out)
        out.sort(key=_arrival)  # in the order they came: a burst of ticks is run in order
        return out

    def destroy(self) -> None:
        """Release the subscriptions and the wait set (before the node is destroyed)."""
        for handle in self.handles.values():
            handle.destroy_when_not_in_use()
        self.handles.clear()
        self._wait_set.destroy_when_not_in_use()
        self._signals.destroy()
        self._take.destroy()


def _arrival(message: tuple[str, bytes, float, bytes]) -> float:
    return message[2]


def raw_sender(publisher: Any) -> Any:
    """``publisher.publish`` for serialized messages, without rclpy's per-call type dispatch and handle
    guard (the data thread sends bytes only, and destroys its publishers only after it has stopped)."""
    return publisher.handle.publish_raw
