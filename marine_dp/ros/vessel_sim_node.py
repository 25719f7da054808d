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
The ``vessel_sim`` node: the 3-DOF model integrated with RK4, the wrench held.

Publishes ``odom`` (nav_msgs/Odometry), ``disturbance`` (the true d(t) it applies,
geometry_msgs/WrenchStamped, every ``disturbance_decimation`` steps) and, in lockstep,
``/clock``; subscribes to ``wrench``.

* realtime: a timer advances the plant by ``step_period`` and publishes; the last wrench
  is held (zero-order hold) until a new one arrives.  With ``publish_clock`` (the
  default) the simulator is the clock, as in lockstep: the timer runs on the steady wall
  clock, the state of step k is stamped ``k * step_period`` and ``/clock`` carries that
  time, so every node run with ``use_sim_time:=true`` shares one time base whatever
  its start (a process started 58 ms later no longer sees a reference 58 ms off).
  The first state waits (up to 5 s) for its wrench, so the run starts as in lockstep;
  later steps whose wrench does not answer the previous state (it came late) are counted
  in ``/diagnostics``, with the achieved real-time factor.  Without ``publish_clock`` the
  timer and the stamps are the node clock's.
* lockstep: the node is the clock.  It publishes the state of step k stamped
  ``t_k = k * step_period`` and advances to step k+1 only when the wrench stamped
  ``t_k`` has arrived.  If none comes within ``lockstep_resend_timeout`` wall seconds
  it sends the same state again (liveness only: a repeat is identical).
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from marine_dp.ros import io as ros_io
from marine_dp.core.errors import ConfigError
from marine_dp.core.model import vessel_from_params, VesselSimulator


def build_simulator(p):
    """Build the VesselSimulator of validated ``vessel_sim`` parameters."""
    params, eta0, nu0, disturbance = vessel_from_params(p)
    return VesselSimulator(params, eta0, nu0, disturbance, p['integration_step'])


class VesselSimNode(Node):
    """Simulate the vessel and publish its state; see the module docstring."""

    NAME = 'vessel_sim'
    FIRST_ANSWER_TIMEOUT = 5.0  # wall s that realtime waits for the answer to state 0
    START_SETTLE = 0.25         # wall s the loop stays connected before the first state

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.params = ros_io.declare_schema(self, 'vessel_sim')
        p = self.params
        self.frames = ros_io.Frames(p)
        self.sim = build_simulator(p)
        self.period_ns = ros_io.seconds_to_ns(p['step_period'])
        if self.period_ns <= 0:
            raise ConfigError('step_period', 'rounds to zero nanoseconds')
        self.lockstep = p['time_mode'] == 'lockstep'
        self.end_ns = ros_io.seconds_to_ns(p['duration']) if p['duration'] > 0 else None
        self.tau = np.zeros(3)
        self.k = 0
        self.done = False
        self.wall_started_ns = self.wall_done_ns = None  # for rate figures
        self.start_allowed = True  # an in-process bringup may hold the start (recorder)
        self.wrench_monitor = ros_io.InputMonitor(self, ros_io.WRENCH_TOPIC)
        self.last_wrench_ns = None
        self.odom_pub = self.create_publisher(Odometry, ros_io.ODOM_TOPIC, ros_io.STREAM_QOS)
        self.dist_pub = self.create_publisher(WrenchStamped, ros_io.DISTURBANCE_TOPIC,
                                              ros_io.STREAM_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.sim_clock = self.lockstep or p['publish_clock']
        if p['publish_clock'] and self.get_parameter('use_sim_time').value:
            raise ConfigError('use_sim_time', 'must be false: vessel_sim publishes /clock '
                                              '(publish_clock) and is the clock')
        self.clock_pub = None
        if p['publish_clock']:
            self.clock_pub = self.create_publisher(ClockMsg, '/clock', ros_io.STREAM_QOS)
        self.late_wrenches = 0      # realtime: steps integrated without the answer to the last
        self._connected_since = None  # wall ns since when the start gate has held
        # Outgoing messages are filled again each step (publish copies them).
        self._clock_out, self._odom_out, self._dist_out = ClockMsg(), Odometry(), WrenchStamped()
        self.create_subscription(WrenchStamped, ros_io.WRENCH_TOPIC, self.on_wrench,
                                 ros_io.STREAM_QOS)
        self.diag_every = max(1, round(p['diagnostics_period'] / p['step_period']))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            self.started = False
            self.sent_wall_ns = None
            self.create_timer(0.01, self.lockstep_watchdog, clock=self._wall)
        else:
            self.started = False
            self.create_timer(p['step_period'], self.realtime_tick,
                              clock=self._wall if self.sim_clock else None)

    # --- state out ---------------------------------------------------------------------

    def stamp_ns(self):
        """Stamp of the current step: ``k * step_period`` (the sim is the clock) or now."""
        if self.sim_clock:
            return self.k * self.period_ns
        return self.get_clock().now().nanoseconds

    def publish_state(self, stamp_ns):
        """Publish /clock (lockstep), the disturbance and the odometry of the current step."""
        if self.clock_pub is not None:
            ros_io.set_stamp(self._clock_out.clock, stamp_ns)
            self.clock_pub.publish(self._clock_out)
        if self.k % self.params['disturbance_decimation'] == 0:
            d = self.sim.disturbance(self.sim.t)
            self.dist_pub.publish(ros_io.wrench_msg(d, stamp_ns, self.frames.body,
                                                    self.frames.convention, self._dist_out))
        self.odom_pub.publish(ros_io.odometry_msg(self.sim.eta, self.sim.nu, stamp_ns,
                                                  self.frames, self._odom_out))
        if self.k % self.diag_every == 0:
            self.publish_diagnostics(stamp_ns)

    def publish_diagnostics(self, stamp_ns):
        """Publish the node's status on /diagnostics."""
        level, message = DiagnosticStatus.OK, 'simulating'
        if self.wrench_monitor.total_dropped():
            level, message = DiagnosticStatus.WARN, 'dropped wrench messages'
        values = self.wrench_monitor.key_values() + [
            ros_io.KeyValue(key='sim time (s)', value=f'{self.sim.t:.6f}'),
            ros_io.KeyValue(key='steps', value=str(self.k))]
        if not self.lockstep and self.wall_started_ns is not None:
            wall = (self._wall.now().nanoseconds - self.wall_started_ns) * 1e-9
            rtf = self.sim.t / wall if wall > 0 else 1.0
            values += [ros_io.KeyValue(key='real-time factor', value=f'{rtf:.3f}'),
                       ros_io.KeyValue(key='late wrenches', value=str(self.late_wrenches))]
        self.diag_pub.publish(ros_io.diagnostic_array(self, stamp_ns, level, message, values))

    # --- wrench in ---------------------------------------------------------------------

    def on_wrench(self, msg):
        """Take a wrench command; in lockstep, the answer that advances the simulation."""
        stamp = ros_io.stamp_to_ns(msg.header.stamp)
        tau = self.wrench_monitor.decode(ros_io.tau_from_wrench, msg, self.frames)
        if tau is None:
            return
        if self.lockstep:
            if not self.started or self.done or stamp != self.stamp_ns():
                return  # an answer to a step already taken (after a resend): ignore
            self.wrench_monitor.accept_stamp(stamp)
            self.tau = tau
            self.advance()
            return
        if self.wrench_monitor.accept_stamp(stamp, allow_equal=True):
            self.tau = tau
            self.last_wrench_ns = stamp

    def advance(self):
        """Integrate one step with the held wrench and publish the new state."""
        self.sim.t = self.k * self.sim_period()
        self.sim.advance(self.tau, self.sim_period())
        self.k += 1
        stamp = self.stamp_ns()
        if self.end_ns is not None and stamp >= self.end_ns:
            self.done = True
            self.wall_done_ns = self._wall.now().nanoseconds
            self.get_logger().info(f'simulated {self.params["duration"]} s: done')
            return
        self.publish_state(stamp)
        self.sent_wall_ns = self._wall.now().nanoseconds

    def sim_period(self):
        """Return the simulated seconds per step."""
        return self.params['step_period']

    # --- drivers -----------------------------------------------------------------------

    def loop_connected(self):
        """
        Return True once the loop is connected and has stayed so for START_SETTLE s.

        Connected: ``odom`` has ``wait_for_subscribers`` subscribers, ``wrench`` a
        publisher, and, while a trajectory publishes ``reference``, that topic has as many
        subscribers as ``odom`` needs.  No participant can see whether two others (the
        trajectory and a recorder) have matched each other, so the simulator waits a little
        longer than it can see: a recorder then has the first reference too.
        """
        n = self.params['wait_for_subscribers']
        now = self._wall.now().nanoseconds
        ref = self.resolve_topic_name(ros_io.REFERENCE_TOPIC)
        if not (self.start_allowed and self.odom_pub.get_subscription_count() >= n
                and (self.count_publishers(ref) == 0 or self.count_subscribers(ref) >= n)
                and self.count_publishers(self.resolve_topic_name(ros_io.WRENCH_TOPIC)) > 0):
            self._connected_since = None
            return False
        if self._connected_since is None:
            self._connected_since = now
        return now - self._connected_since >= self.START_SETTLE * 1e9

    def lockstep_watchdog(self):
        """Start when the loop is connected; resend the current state if no answer came."""
        if self.done:
            return
        now = self._wall.now().nanoseconds
        if not self.started:
            if not self.loop_connected():
                return
            self.started = True
            self.wall_started_ns = now
            self.publish_state(self.stamp_ns())
            self.sent_wall_ns = now
            return
        timeout = ros_io.seconds_to_ns(self.params['lockstep_resend_timeout'])
        if now - self.sent_wall_ns > timeout:
            self.get_logger().warning(f'no wrench for step {self.k} within the resend '
                                      'timeout: sending the state again',
                                      throttle_duration_sec=5.0)
            self.publish_state(self.stamp_ns())
            self.sent_wall_ns = now

    def realtime_tick(self):
        """Advance one step_period of simulated time and publish (realtime mode)."""
        if self.done:
            return
        if self.sim_clock and not self.started:
            if not self.loop_connected():
                return
            self.started = True  # the initial state, stamped 0
            self.wall_started_ns = self._clock_sent_ns = self._wall.now().nanoseconds
            self.publish_state(self.stamp_ns())
            return
        if self.sim_clock and self.k == 0 and self.last_wrench_ns != 0:
            now = self._wall.now().nanoseconds
            waited = (now - self.wall_started_ns) * 1e-9
            if waited < self.FIRST_ANSWER_TIMEOUT:
                # The first step waits for its answer, as every step in lockstep.  /clock(0)
                # goes out again every 0.1 s for a node matched after the first one (the
                # trajectory answers it); odometry is not repeated (a repeat is refused).
                if self.clock_pub is not None and now - self._clock_sent_ns > 100_000_000:
                    self.clock_pub.publish(self._clock_out)
                    self._clock_sent_ns = now
                return
            self.get_logger().warning(f'no wrench for the first state within {waited:.1f} s: '
                                      'starting with zero wrench')
        if self.sim_clock and self.k == 0:
            self.wall_started_ns = self._wall.now().nanoseconds
        if self.sim_clock:
            if self.last_wrench_ns != self.stamp_ns():
                self.late_wrenches += 1
            self.sim.t = self.k * self.sim_period()
        self.sim.advance(self.tau, self.sim_period())
        self.k += 1
        if self.end_ns is not None and self.k * self.period_ns >= self.end_ns:
            self.done = True
            self.get_logger().info(f'simulated {self.params["duration"]} s: done')
            return
        self.publish_state(self.stamp_ns())


def main(args=None):
    """Run the vessel_sim node."""
    return ros_io.run_node(VesselSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
