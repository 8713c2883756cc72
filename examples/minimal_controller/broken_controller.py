"""minimal_controller.py broken on purpose, for the tests of `sapleg conform`; started as minimal_controller.py
is, with one of these before its ROS arguments:

    --fault sign    (the default) the force feedback of (16) enters with the wrong sign,
                    u = x_d'' + M_r^-1 (K_r e + B_r e' + e_F): in contact the foot pushes the harder the more
                    the force exceeds its reference
    --fault stamp   its outputs are stamped one tick (1 ms) after the inputs they answer
    --fault type    torque_command is published as std_msgs/msg/Float64MultiArray, not TorqueCommand
    --fault die     the process exits (code 3) on its first input of graph time >= 2 s
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import minimal_controller  # noqa: E402 - the example beside this file, not a package

FAULT = "sign"


class BrokenController(minimal_controller.MinimalController):
    def __init__(self) -> None:
        super().__init__()
        if FAULT == "type":
            from std_msgs.msg import Float64MultiArray

            qos = self.pub_tau.qos_profile
            self.destroy_publisher(self.pub_tau)
            self.pub_tau = self.create_publisher(Float64MultiArray, "torque_command", qos)
            self.raw_publish = self.pub_tau.publish
            self.pub_tau.publish = lambda cmd: self.raw_publish(Float64MultiArray(data=list(cmd.torque)))

    def answer(self, state, ref) -> None:  # noqa: ANN001 - the example's message types
        if FAULT == "sign":
            # e_F = F_d - F enters (16) with a minus sign; flipping F_d and F about each other flips it
            pad = np.array([0.0, self.pad_weight])
            f_tared = np.array(state.force) + pad
            ref.force = (2.0 * f_tared - np.array(ref.force)).tolist()  # F_d' - F = -(F_d - F)
        elif FAULT == "stamp":
            stamp = state.header.stamp
            stamp.nanosec += 1_000_000  # one tick late (the header's nanosec stays below 1e9: ticks are 1 ms)
            if stamp.nanosec >= 1_000_000_000:
                stamp.sec, stamp.nanosec = stamp.sec + 1, stamp.nanosec - 1_000_000_000
        elif FAULT == "die" and state.header.stamp.sec >= 2:
            os._exit(3)
        super().answer(state, ref)


def main() -> int:
    global FAULT
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fault", choices=("sign", "stamp", "type", "die"), default="sign")
    ours, _ = parser.parse_known_args(sys.argv[1 : sys.argv.index("--ros-args") if "--ros-args" in sys.argv else None])
    FAULT = ours.fault
    minimal_controller.MinimalController = BrokenController
    return minimal_controller.main()


if __name__ == "__main__":
    sys.exit(main())
