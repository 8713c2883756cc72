"""The paper's fixed impedance law, eqs (14) and (16), as one plain rclpy node: a controller of your own
for the SAP leg's graph (scripts/launch_graph.sh --external controller), written without a line of the
sap_leg package: rclpy, numpy and the built interfaces (sap_leg_interfaces) only.

    python minimal_controller.py --ros-args -r __ns:=/sap/leg -r __node:=controller --params-file controller.yaml

It takes leg_state (q, q', effort, the force sensor's raw reading) and reference (x_d, x_d', x_d'', F_d)
of each control tick and answers with torque_command and parameter_estimate stamped with that tick
(docs/your-node.md): the target impedance (16) gives the foot's commanded acceleration
u = x_d'' + M_r^-1 (K_r e + B_r e' - e_F), and the computed-torque law (14) with the believed model
tau_d = J^T (M*(q) u + h*(q, q') - F_raw), M* = J^-T M J^-1, h* = J^-T (h - M J^-1 J' q'), saturated at the
torque limit. Its model and gains are ROS parameters (the params file launch_graph.sh writes for the node).
"""

from __future__ import annotations

import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sap_leg_interfaces.msg import LegState, ParameterEstimate, Reference, TorqueCommand


class MinimalController(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        p = {
            name: self.declare_parameter(name, default).value
            for name, default in (
                ("link_lengths_m", [0.3, 0.3]),  # m
                ("com_fraction", [0.5, 0.5]),  # COM distance / link length
                ("gravity_m_s2", 9.81),
                ("pad_mass_kg", 0.25),  # the sensor pad, its weight in the raw reading
                ("theta_hat_0", [0.0, 0.5, 0.0, 0.5]),  # believed [I1 kg m^2, m1 kg, I2 kg m^2, m2 kg]
                ("target_inertia_kg", [1.0, 1.0]),  # M_r
                ("target_damping_n_s_per_m", [30.0, 30.0]),  # B_r
                ("target_stiffness_n_per_m", [225.0, 225.0]),  # K_r
                ("torque_limit_n_m", [15.0, 15.0]),
                ("mode", "lockstep"),
                ("qos_depth", 1000),
            )
        }
        self.l1, self.l2 = p["link_lengths_m"]
        self.lc1, self.lc2 = self.l1 * p["com_fraction"][0], self.l2 * p["com_fraction"][1]
        self.g = p["gravity_m_s2"]
        self.pad_weight = p["pad_mass_kg"] * self.g
        self.theta = np.array(p["theta_hat_0"], dtype=float)
        self.m_r, self.b_r, self.k_r = (
            np.array(p[k], dtype=float)
            for k in ("target_inertia_kg", "target_damping_n_s_per_m", "target_stiffness_n_per_m")
        )
        self.limit = np.array(p["torque_limit_n_m"], dtype=float)
        lockstep = p["mode"] == "lockstep"
        depth = int(p["qos_depth"])
        durability = DurabilityPolicy.TRANSIENT_LOCAL if lockstep else DurabilityPolicy.VOLATILE
        writer = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=durability
        )
        reader = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE if lockstep else ReliabilityPolicy.BEST_EFFORT,
            durability=durability,
        )
        self.pub_tau = self.create_publisher(TorqueCommand, "torque_command", writer)
        self.pub_est = self.create_publisher(ParameterEstimate, "parameter_estimate", writer)
        self.states: dict[int, LegState] = {}
        self.refs: dict[int, Reference] = {}
        self.create_subscription(LegState, "leg_state", lambda m: self.arrived(self.states, m), reader)
        self.create_subscription(Reference, "reference", lambda m: self.arrived(self.refs, m), reader)

    def arrived(self, store: dict, msg) -> None:  # noqa: ANN001 - one of the two message types
        """A control tick's input: when both of that tick's are in, answer it (older unanswered ones go)."""
        tick = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        store[tick] = msg
        if tick in self.states and tick in self.refs:
            self.answer(self.states.pop(tick), self.refs.pop(tick))
            for old in [t for t in (*self.states, *self.refs) if t < tick]:
                self.states.pop(old, None)
                self.refs.pop(old, None)

    def answer(self, state: LegState, ref: Reference) -> None:
        q, qd = np.array(state.position), np.array(state.velocity)
        f_raw = np.array(state.force)
        s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
        s2, c2 = np.sin(q[1]), np.cos(q[1])
        foot = np.array([self.l1 * c1 + self.l2 * c12, self.l1 * s1 + self.l2 * s12])  # G(q)
        jac = np.array([[-self.l1 * s1 - self.l2 * s12, -self.l2 * s12], [self.l1 * c1 + self.l2 * c12, self.l2 * c12]])
        w1, w12 = qd[0], qd[0] + qd[1]
        jdot_qd = np.array(
            [-self.l1 * c1 * w1**2 - self.l2 * c12 * w12**2, -self.l1 * s1 * w1**2 - self.l2 * s12 * w12**2]
        )
        i1, m1, i2, m2 = self.theta
        l1, lc1, lc2, g = self.l1, self.lc1, self.lc2, self.g
        m12 = i2 + m2 * (lc2**2 + l1 * lc2 * c2)
        mass = np.array(
            [[i1 + m1 * lc1**2 + i2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2), m12], [m12, i2 + m2 * lc2**2]]
        )
        k = m2 * l1 * lc2 * s2
        bias = np.array(
            [
                -k * (2 * qd[0] * qd[1] + qd[1] ** 2) + (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12,
                k * qd[0] ** 2 + m2 * lc2 * g * c12,
            ]
        )
        x_d, xd_d, xdd_d, f_d = (np.array(v) for v in (ref.position, ref.velocity, ref.acceleration, ref.force))
        e, e_dot = x_d - foot, xd_d - jac @ qd
        e_f = f_d - (f_raw + np.array([0.0, self.pad_weight]))  # the pad's weight tared
        u = xdd_d + (self.k_r * e + self.b_r * e_dot - e_f) / self.m_r  # (16)
        qdd = np.linalg.solve(jac, u - jdot_qd)
        force = np.linalg.solve(jac.T, mass @ qdd + bias)  # M* u + h*
        tau = np.clip(jac.T @ (force - f_raw), -self.limit, self.limit)  # (14)
        cmd = TorqueCommand(torque=tau.tolist())
        cmd.header.stamp = state.header.stamp
        est = ParameterEstimate(
            theta_hat=self.theta.tolist(), impedance_error=(e_dot + self.b_r / self.m_r * e).tolist()
        )
        est.header.stamp = state.header.stamp
        self.pub_tau.publish(cmd)
        self.pub_est.publish(est)


def main() -> int:
    rclpy.init(args=sys.argv)
    node = MinimalController()
    # rclpy's events executor (its loop in C++): at 333 Hz this node took 0.32-0.34 cores with it against
    # 0.52-0.53 with rclpy.spin's default executor, beside a realtime graph on two cores (three pairs of
    # runs); rclpy 7.1.6 runs its callbacks in bounded spins only, hence spin_once with a timeout
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
