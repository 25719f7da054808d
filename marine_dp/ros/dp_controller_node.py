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
(trajectory_msgs/MultiDOFJointTrajectory); publishes ``wrench``
(geometry_msgs/WrenchStamped, body frame) and, every ``tuning_decimation`` steps,
what a user tunes by: ``~/z1``, ``~/z2`` (geometry_msgs/Vector3Stamped: x, y and yaw
rows in the wire's world and body frames), ``~/disturbance_estimate`` (d_hat,
WrenchStamped), ``~/theta_hat`` and ``~/fourier_weights`` (std_msgs/Float64MultiArray
with labelled dimensions); and ``/diagnostics``.

* realtime: the law runs on each fresh odometry message, with the reference of its stamp
  (or the latest before it, extrapolated to it), and the wrench carries the odometry's stamp
  (``realtime_trigger: timer`` runs it on a timer at ``control_period`` instead).
  A watchdog on the node clock treats odometry or a reference older than
  ``input_timeout`` as lost: zero wrench and an ERROR status until it returns.
  It waits up to ``input_timeout`` for the first reference (and then answers the odometry
  that waited); with none by then it holds the first pose it received (station
  keeping), with a WARN status.
* lockstep: it answers each odometry stamp with one wrench of the same stamp, once
  the reference of that stamp has arrived.  A repeated odometry stamp (the
  simulator's resend) gets the same wrench again, not a second controller step.

A message with NaN or Inf, a quaternion that is not of unit length, a stamp that
goes backwards or a wrong frame id is dropped and counted.  Every step goes through the
safety :class:`~marine_dp.core.safety.Supervisor`: the wrench is never non-finite nor beyond
``safety.max_wrench``, implausible estimates are reset, a tracking error beyond its limit
freezes the adaptation, and the health monitor's warnings reach ``/diagnostics``.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory

from marine_dp.core import kinematics as kin
from marine_dp.ros import io as ros_io
from marine_dp.core import safety
from marine_dp.core.controller import THETA_NAMES
from marine_dp.core.reference import ReferenceBuffer, Setpoint

_LEVELS = {safety.OK: DiagnosticStatus.OK, safety.WARN: DiagnosticStatus.WARN,
           safety.ERROR: DiagnosticStatus.ERROR}


class DpControllerNode(Node):
    """Run the controller; see the module docstring."""

    NAME = 'dp_controller'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.params = ros_io.declare_schema(self, 'dp_controller')
        p = self.params
        self.supervisor = safety.make_supervisor(p)
        self.controller = self.supervisor.controller
        self.frames = ros_io.Frames(p)
        self.lockstep = p['time_mode'] == 'lockstep'
        self.odom_monitor = ros_io.InputMonitor(self, ros_io.ODOM_TOPIC)
        self.ref_monitor = ros_io.InputMonitor(self, ros_io.REFERENCE_TOPIC)
        self.steps = 0
        self.first_pose = None
        self.ever_referenced = False
        self.latest_odom = None     # (stamp_ns, eta, nu)
        self.first_odom_ns = None   # realtime: when the first odometry came (node clock)
        self.pending_odom = None    # realtime: an odometry stamp waiting for the first reference
        self.latest_ref_ns = None   # the newest reference's stamp (for the timeout)
        self.realtime_refs = ReferenceBuffer()  # realtime: by stamp, the exact one if it came
        self.pending_refs = {}      # lockstep: stamp_ns -> reference
        self.last_answer = None     # lockstep: (stamp_ns, wrench message)
        self.status = (DiagnosticStatus.OK, 'starting')
        self._worst = None          # the worst status since the last diagnostics report
        self._reported_drops = 0

        self._wrench_out = WrenchStamped()  # filled again each step (publish copies it)
        qos = ros_io.STREAM_QOS
        self.wrench_pub = self.create_publisher(WrenchStamped, ros_io.WRENCH_TOPIC, qos)
        self.z1_pub = self.create_publisher(Vector3Stamped, '~/z1', qos)
        self.z2_pub = self.create_publisher(Vector3Stamped, '~/z2', qos)
        self.dhat_pub = self.create_publisher(WrenchStamped, '~/disturbance_estimate', qos)
        self.theta_pub = self.create_publisher(Float64MultiArray, '~/theta_hat', qos)
        self.weights_pub = self.create_publisher(Float64MultiArray, '~/fourier_weights', qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(Odometry, ros_io.ODOM_TOPIC, self.on_odom, qos)
        self.create_subscription(MultiDOFJointTrajectory, ros_io.REFERENCE_TOPIC,
                                 self.on_reference, qos)
        self.diag_ns = ros_io.seconds_to_ns(p['diagnostics_period'])
        self._next_diag_ns = 0
        if not self.lockstep:
            self._last_step_ns = None
            self.create_timer(p['control_period'], self.on_timer)
            self.create_timer(p['diagnostics_period'], self.on_diagnostics_timer)
        ros_io.ParameterGuard(self, 'dp_controller', self.params, safety.make_supervisor,
                              self._use_gains)

    def _use_gains(self, merged, built):
        """Apply accepted gains and limits; the adaptive estimates carry on."""
        c, new = self.controller, built.controller
        c.gains = new.gains
        c.normalisation, c.leakage = new.normalisation, new.leakage
        c.e_modification = new.e_modification
        self.supervisor.limits = self.supervisor.health.limits = built.limits
        self.get_logger().info('gains updated')

    # --- inputs ------------------------------------------------------------------------

    def on_odom(self, msg):
        """Take odometry; in lockstep, answer its stamp."""
        stamp = ros_io.stamp_to_ns(msg.header.stamp)
        state = self.odom_monitor.decode(ros_io.state_from_odometry, msg, self.frames)
        if state is None:
            return
        eta, nu = state
        if self.lockstep and self.last_answer is not None and stamp == self.last_answer[0]:
            self.wrench_pub.publish(self.last_answer[1])  # the simulator resent this step
            return
        if not self.odom_monitor.accept_stamp(stamp):
            return
        if self.first_pose is None:
            self.first_pose = eta.copy()
        self.latest_odom = (stamp, eta, nu)
        if self.lockstep:
            self.answer_lockstep()
        elif self.params['realtime_trigger'] == 'odometry':
            now = self.get_clock().now().nanoseconds
            if self.first_odom_ns is None:
                self.first_odom_ns = now
            if self.ever_referenced or now - self.first_odom_ns > ros_io.seconds_to_ns(
                    self.params['input_timeout']):
                self.realtime_step(now, stamp)
            else:
                self.pending_odom = stamp  # answered when the first reference comes

    def on_reference(self, msg):
        """Take a reference."""
        stamp = ros_io.stamp_to_ns(msg.header.stamp)
        ref = self.ref_monitor.decode(ros_io.reference_from_msg, msg, self.frames)
        if ref is None:
            return
        if self.lockstep and self.last_answer is not None and stamp == self.last_answer[0]:
            return  # the repeat of a step already answered
        if not self.ref_monitor.accept_stamp(stamp):
            return
        self.ever_referenced = True
        self.latest_ref_ns = stamp
        if self.lockstep:
            self.pending_refs[stamp] = ref
            self.answer_lockstep()
        else:
            self.realtime_refs.add(stamp, ref)
            if self.pending_odom is not None:
                pending, self.pending_odom = self.pending_odom, None
                self.realtime_step(self.get_clock().now().nanoseconds, pending)

    def hold_reference(self):
        """Return a reference that holds the first pose received."""
        return Setpoint(self.first_pose)(0.0)

    # --- lockstep ----------------------------------------------------------------------

    def answer_lockstep(self):
        """Answer the latest odometry once its reference is here."""
        if self.latest_odom is None:
            return
        stamp, eta, nu = self.latest_odom
        if self.last_answer is not None and stamp <= self.last_answer[0]:
            return
        if self.params['require_reference']:
            ref = self.pending_refs.pop(stamp, None)
            if ref is None:
                return
            for old in [s for s in self.pending_refs if s < stamp]:
                del self.pending_refs[old]
        else:
            ref = self.hold_reference()
        self.status = (DiagnosticStatus.OK, 'tracking')
        msg = self.control(stamp, eta, nu, ref, self.params['control_period'])
        self.last_answer = (stamp, msg)
        if stamp >= self._next_diag_ns:
            self.publish_diagnostics(stamp)
            self._next_diag_ns = stamp + self.diag_ns

    # --- realtime ----------------------------------------------------------------------

    def on_timer(self):
        """Run a step (timer trigger), or only watch the inputs' age (odometry trigger)."""
        now = self.get_clock().now().nanoseconds
        if self.params['realtime_trigger'] == 'timer':
            self.realtime_step(now, now)
        else:
            self.inputs_lost(now)

    def inputs_lost(self, now):
        """If an input is older than the timeout, publish zero, set ERROR and return True."""
        timeout = ros_io.seconds_to_ns(self.params['input_timeout'])
        lost = []
        if self.latest_odom is None or now - self.latest_odom[0] > timeout:
            lost.append('odometry')
        if self.ever_referenced and now - self.latest_ref_ns > timeout:
            lost.append('reference')
        if not lost:
            return False
        hint = ''
        if self.latest_odom is not None and abs(now - self.latest_odom[0]) > 1e9 * 3600:
            hint = (f' (odometry stamped {abs(now - self.latest_odom[0]) * 1e-9:.3g} s away '
                    "from this node's clock: with vessel_sim publishing /clock, run every "
                    'node with use_sim_time:=true)')
        self.status = (DiagnosticStatus.ERROR,
                       f'no {" or ".join(lost)} within {self.params["input_timeout"]} s: '
                       'zero wrench' + hint)
        self.wrench_pub.publish(ros_io.wrench_msg(np.zeros(3), now, self.frames.body,
                                                  self.frames.convention))
        self._last_step_ns = None
        return True

    def realtime_step(self, now, stamp):
        """Run the law with the latest inputs at ``stamp`` (realtime mode)."""
        if self.inputs_lost(now):
            return
        odom_stamp, eta, nu = self.latest_odom
        if self.ever_referenced:
            ref, _ = self.realtime_refs.at(stamp)
            self.status = (DiagnosticStatus.OK, 'tracking')
        else:
            ref = self.hold_reference()
            self.status = (DiagnosticStatus.WARN, 'no reference yet: holding the first pose')
        period = self.params['control_period']
        last = self._last_step_ns
        dt = period if last is None else (stamp - last) * 1e-9
        self._last_step_ns = stamp
        self.control(stamp, eta, nu, ref, min(max(dt, 0.0), 5.0 * period))

    def on_diagnostics_timer(self):
        """Publish diagnostics (realtime mode)."""
        self.publish_diagnostics(self.get_clock().now().nanoseconds)

    # --- output ------------------------------------------------------------------------

    def control(self, stamp, eta, nu, ref, dt):
        """Run the supervised law, publish the wrench; return the wrench message."""
        sup = self.supervisor
        tau = sup.step(dt, eta, nu, ref)
        if sup.level != safety.OK:
            self.status = (_LEVELS[sup.level], sup.message)
            if self._worst is None or self.status[0] > self._worst[0]:
                self._worst = self.status  # a one-sample ERROR still reaches /diagnostics
            if sup.level == safety.ERROR:  # (one call site per severity, as rclpy wants)
                self.get_logger().error(sup.message, throttle_duration_sec=1.0)
            else:
                self.get_logger().warning(sup.message, throttle_duration_sec=1.0)
        msg = ros_io.wrench_msg(tau, stamp, self.frames.body, self.frames.convention,
                                self._wrench_out)
        self.wrench_pub.publish(msg)
        if self.steps % self.params['tuning_decimation'] == 0 and self.controller.last:
            self.publish_tuning(stamp)
        self.steps += 1
        return msg

    def publish_tuning(self, stamp):
        """Publish z1, z2, d_hat, theta_hat and the Fourier weights."""
        c, conv = self.controller, self.frames.convention
        law = c.last
        for pub, vec, frame in ((self.z1_pub, kin.rate_to_wire(law.z1, conv), self.frames.world),
                                (self.z2_pub, kin.body_to_wire(law.z2, conv), self.frames.body)):
            m = Vector3Stamped()
            m.header.stamp = ros_io.ns_to_stamp(stamp)
            m.header.frame_id = frame
            m.vector.x, m.vector.y, m.vector.z = (float(v) for v in vec)
            pub.publish(m)
        self.dhat_pub.publish(ros_io.wrench_msg(c.disturbance_estimate(), stamp,
                                                self.frames.body, conv))
        theta = Float64MultiArray()
        theta.layout.dim = [MultiArrayDimension(label='theta: ' + ' '.join(THETA_NAMES),
                                                size=len(THETA_NAMES), stride=len(THETA_NAMES))]
        theta.data = [float(v) for v in c.theta_hat]
        self.theta_pub.publish(theta)
        rows, h = c.W.shape[0], c.gains.h
        weights = Float64MultiArray()
        weights.layout.dim = [
            MultiArrayDimension(label=f'row: E(3) D_1..D_{h}(3 each) F_1..F_{h}(3 each)',
                                size=rows, stride=rows * 3),
            MultiArrayDimension(label='column: surge sway yaw (model frame FRD)', size=3,
                                stride=3)]
        weights.data = [float(v) for v in c.W.ravel()]
        self.weights_pub.publish(weights)

    def publish_diagnostics(self, stamp):
        """Publish the worst status since the last report (or the current one) on /diagnostics."""
        level, message = self.status
        if self._worst is not None and self._worst[0] > level:
            level, message = self._worst[0], f'{self._worst[1]} (since the last report)'
        self._worst = None
        drops = self.odom_monitor.total_dropped() + self.ref_monitor.total_dropped()
        if level == DiagnosticStatus.OK and drops > self._reported_drops:
            level, message = DiagnosticStatus.WARN, 'dropped bad input messages'
        self._reported_drops = drops
        values = self.odom_monitor.key_values() + self.ref_monitor.key_values() + [
            ros_io.KeyValue(key='controller steps', value=str(self.steps)),
            *(ros_io.KeyValue(key=k, value=v) for k, v in self.supervisor.status_values()),
            ros_io.KeyValue(key='harmonics', value=str(self.controller.gains.h)),
            ros_io.KeyValue(key='time mode', value=self.params['time_mode'])]
        if self.controller.last is not None:
            values.append(ros_io.KeyValue(key='|z1|',
                                          value=f'{np.linalg.norm(self.controller.last.z1):.6g}'))
        self.diag_pub.publish(ros_io.diagnostic_array(self, stamp, level, message, values))


def main(args=None):
    """Run the dp_controller node."""
    return ros_io.run_node(DpControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
