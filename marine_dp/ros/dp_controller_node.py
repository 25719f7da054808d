# Copyright 2026 marine_dp authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The ``dp_controller`` node: the paper's adaptive law between odometry and wrench.

Subscribes to ``odom`` (nav_msgs/Odometry) and ``reference``
(trajectory_msgs/MultiDOFJointTrajectory), with ``actuation_feedback`` ``wrench/achieved``
and with ``feedforward.enabled`` ``estimate/feedforward`` (geometry_msgs/WrenchStamped, body
frame: the state estimator's estimate of the environment wrench, taken off each command);
publishes ``wrench``
(geometry_msgs/WrenchStamped, body frame) and, every ``tuning_decimation`` steps,
what a user tunes by: ``~/z1``, ``~/z2`` (geometry_msgs/Vector3Stamped: x, y and yaw
rows in the wire's world and body frames), ``~/disturbance_estimate`` (d_hat,
WrenchStamped), ``~/theta_hat`` and ``~/fourier_weights`` (std_msgs/Float64MultiArray
with labelled dimensions); and ``/diagnostics``.

The node only wires: it decodes each message, hands it to
:class:`~marine_dp.runtime.controller.ControllerRuntime` (the lockstep and realtime
protocol, the watchdog and the safety supervisor, ROS-free) and publishes what that
returns.  A message with NaN or Inf, a quaternion that is not of unit length, a stamp that
goes backwards or a wrong frame id is dropped and counted.  With
``exit_on_simulation_done`` (the default) the node exits with code 0 when the simulator
says on ``simulation_done`` that its run is over.

With ``snapshot.file`` it keeps its adaptive estimates there and resumes them when it
starts again (:mod:`marine_dp.runtime.snapshot`); the line it logs at start says whether.

A lifecycle node (:mod:`marine_dp.ros.lifecycle`): with ``autostart`` (the default) it
configures and activates itself; inactive, it publishes no wrench (one zero wrench on
deactivate in realtime) and drops its inputs, counted under 'inactive'.
"""

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from marine_dp.core import kinematics as kin
from marine_dp.core import safety
from marine_dp.core.assembly import make_supervisor
from marine_dp.ros.diagnostics import clock_error, diagnostic_array, drop_warner, log_event
from marine_dp.ros.frames import Frames
from marine_dp.ros.messages import (array_output, reference_points, state_from_odometry,
                                    tau_from_wrench, vector_output, wrench_output)
from marine_dp.ros.parameters import declare_schema, ParameterGuard
from marine_dp.ros.qos import INPUT_QOS, STREAM_QOS
from marine_dp.ros.runner import exit_on_simulation_done, Finished, run_node
from marine_dp.ros.serialization import SerializedInput
from marine_dp.runtime.inputs import (ACHIEVED_TOPIC, FEEDFORWARD_TOPIC, ODOM_TOPIC,
                                      REFERENCE_TOPIC, WRENCH_TOPIC)
from marine_dp.ros.lifecycle import ManagedNode
from marine_dp.runtime.controller import ControllerRuntime


def weights_row_label(h):
    """Return the row label of the Fourier weights for ``h`` harmonics."""
    if h == 0:
        return 'row: E(3)'
    if h == 1:
        return 'row: E(3) D_1(3) F_1(3)'
    return f'row: E(3) D_1..D_{h}(3 each) F_1..F_{h}(3 each)'


class DpControllerNode(ManagedNode):
    """Run the controller; see the module docstring."""

    NAME = 'dp_controller'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.params = declare_schema(self, 'dp_controller')
        self.frames = Frames(self.params)
        self.finished = Finished()
        exit_on_simulation_done(self)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        ParameterGuard(self, 'dp_controller', self.params, make_supervisor,
                       self._use_gains)
        self.autostart()

    def configure(self):
        """Build the runtime from the parameters; subscribe, advertise, start the timers."""
        p = self.params
        self.runtime = ControllerRuntime(p, drop_warner(self),
                                         clock_error(self))
        outcome, line = self.runtime.snapshot_message
        if outcome == 'refused':
            self.get_logger().warning(line)
        elif outcome != 'off':
            self.get_logger().info(line)
        self.frames = Frames(p)
        # The wrench and the tuning topics are published serialized, their changing fields
        # written into fixed bytes (SerializedOutput).
        f = self.frames
        self._wrench_out = wrench_output(f.body, f.convention)
        self._dhat_out = wrench_output(f.body, f.convention)
        self._z1_out, self._z2_out = vector_output(f.world), vector_output(f.body)
        c = self.controller  # its shape is fixed (harmonics, controller.type: read-only)
        names, rows = c.theta_names, c.W.shape[0]
        self._theta_out = array_output(
            (('theta: ' + ' '.join(names), len(names), len(names)),))
        self._weights_out = array_output((
            (getattr(c, 'weights_label', None) or weights_row_label(c.gains.h), rows, rows * 3),
            ('column: surge sway yaw (model frame FRD)', 3, 3)))
        qos = STREAM_QOS
        pubs = [('wrench_pub', WrenchStamped, WRENCH_TOPIC),
                ('z1_pub', Vector3Stamped, '~/z1'), ('z2_pub', Vector3Stamped, '~/z2'),
                ('dhat_pub', WrenchStamped, '~/disturbance_estimate'),
                ('theta_pub', Float64MultiArray, '~/theta_hat'),
                ('weights_pub', Float64MultiArray, '~/fourier_weights')]
        for attr, msg_type, topic in pubs:
            setattr(self, attr, self.made('publisher', self.create_lifecycle_publisher(
                msg_type, topic, qos)))
        subs = [(Odometry, ODOM_TOPIC, self.on_odom),
                (MultiDOFJointTrajectory, REFERENCE_TOPIC, self.on_reference)]
        if p['actuation_feedback']:
            subs.append((WrenchStamped, ACHIEVED_TOPIC, self.on_achieved))
        if p['feedforward.enabled']:
            self._ff_input = SerializedInput(WrenchStamped)  # its own layouts
            self.made('subscription', self.create_subscription(
                WrenchStamped, FEEDFORWARD_TOPIC, self.on_feedforward, INPUT_QOS,
                raw=True))
        # Taken serialized, decoded by SerializedInput (faster than rclpy's own).
        self._inputs = {}
        for msg_type, topic, callback in subs:
            self._inputs[msg_type] = SerializedInput(msg_type)
            self.made('subscription', self.create_subscription(msg_type, topic, callback,
                                                               INPUT_QOS,
                                                               raw=True))
        if not self.runtime.lockstep:
            self.made('timer', self.create_timer(p['control_period'], self.on_timer))
            self.made('timer', self.create_timer(p['diagnostics_period'],
                                                 self.on_diagnostics_timer))

    def safe_command(self):
        """Realtime: one zero wrench (stamped monotonically); lockstep: nothing."""
        if self.runtime is not None:
            self.emit(self.runtime.stop(self.now_ns()))

    # The runtime's parts that tests and tools read.
    supervisor = property(lambda self: self.runtime.supervisor)
    controller = property(lambda self: self.runtime.controller)
    odom_monitor = property(lambda self: self.runtime.odom)
    ref_monitor = property(lambda self: self.runtime.ref)

    def _use_gains(self, merged, built):
        """Apply accepted gains and limits; the adaptive estimates carry on."""
        if self.runtime is not None:  # unconfigured: configure builds from the new values
            self.runtime.use(built)
        self.get_logger().info('gains updated')

    def now_ns(self):
        """Return the node clock in integer nanoseconds."""
        return self.get_clock().now().nanoseconds

    # --- wiring ------------------------------------------------------------------------

    def _take(self, monitor, msg_type, data, convert):
        """Return ``(stamp ns, convert(message))`` of serialized ``data``, or None if dropped."""
        if self.drop_inactive(monitor):
            return None
        return self._inputs[msg_type].take_stamped(monitor, data, convert, self.frames)

    def on_odom(self, data):
        """Decode odometry and hand it to the runtime."""
        got = self._take(self.runtime.odom, Odometry, data, state_from_odometry)
        if got is not None:
            self.emit(self.runtime.on_odom(got[0], *got[1], self.now_ns()))

    def on_reference(self, data):
        """Decode a reference and hand its points to the runtime, in order."""
        if self.drop_inactive(self.runtime.ref):
            return
        points = self._inputs[MultiDOFJointTrajectory].take(self.runtime.ref, data,
                                                            reference_points,
                                                            self.frames)
        if points is not None:
            now = self.now_ns()
            for stamp, reference in points:
                self.emit(self.runtime.on_reference(stamp, reference, now))

    def on_achieved(self, data):
        """Decode the allocator's achieved wrench and hand it to the runtime."""
        got = self._take(self.runtime.achieved, WrenchStamped, data, tau_from_wrench)
        if got is not None:
            self.emit(self.runtime.on_achieved(got[0], got[1], self.now_ns()))

    def on_feedforward(self, data):
        """Decode the estimator's feedforward wrench and hand it to the runtime."""
        monitor = self.runtime.ff_input
        if self.drop_inactive(monitor):
            return
        got = self._ff_input.take_stamped(monitor, data, tau_from_wrench, self.frames)
        if got is not None:
            self.emit(self.runtime.on_feedforward(got[0], got[1], self.now_ns()))

    def on_timer(self):
        """Realtime: the runtime's step or watchdog (only while active)."""
        if self.active:
            self.emit(self.runtime.on_timer(self.now_ns()))

    def on_diagnostics_timer(self):
        """Realtime: publish diagnostics."""
        self.publish_diagnostics(self.now_ns())

    def emit(self, events):
        """Publish the runtime's events."""
        for event in events:
            kind = event[0]
            if kind == 'wrench':
                self.wrench_pub.publish(self._wrench_out(event[1], event[2]))
            elif kind == 'tuning':
                self.publish_tuning(event[1])
            elif kind == 'diagnostics':
                self.publish_diagnostics(event[1])
            else:
                log_event(self, event[1], event[2])

    # --- output ------------------------------------------------------------------------

    def publish_tuning(self, stamp):
        """Publish z1, z2, d_hat, theta_hat and the Fourier weights (serialized)."""
        c, conv = self.controller, self.frames.convention
        law = c.last
        self.z1_pub.publish(self._z1_out(stamp, kin.rate_to_wire(law.z1, conv)))
        self.z2_pub.publish(self._z2_out(stamp, kin.body_to_wire(law.z2, conv)))
        self.dhat_pub.publish(self._dhat_out(stamp, c.disturbance_estimate()))
        self.theta_pub.publish(self._theta_out(None, c.theta_hat))
        self.weights_pub.publish(self._weights_out(None, c.W.ravel()))

    def publish_diagnostics(self, stamp):
        """Publish the runtime's status on /diagnostics (inactive: OK, saying so)."""
        level, message, values = self.runtime.diagnostics()
        if not self.active:
            level, message = safety.OK, 'inactive (lifecycle): no wrench published'
        values = values + [('lifecycle', 'active' if self.active else 'inactive')]
        self.diag_pub.publish(diagnostic_array(self, stamp, level, message, values))


def main(args=None):
    """Run the dp_controller node."""
    return run_node(DpControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
