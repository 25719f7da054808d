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
The ``trajectory`` node: eta_d with its analytic first and second derivatives.

Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, one point: the
desired pose as its transform, the world-frame rates as its velocity and
acceleration, stamped with the time it holds at).

* realtime: a timer on the node clock publishes eta_d(t) every ``publish_period``.
  With ``use_sim_time:=true`` (vessel_sim publishing ``/clock``) it publishes on the
  ``/clock`` messages instead, the one time base of every node (t = 0 is the simulator's
  first state): at clock t, eta_d of the publish grid up to one period ahead, so the
  reference of each state is there before the state; on the wall clock t counts from
  this node's start.
* lockstep: it answers every ``/clock`` message with eta_d at that stamp, so the
  controller gets the reference of exactly the step it is answering.
"""

from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from marine_dp.ros import io as ros_io
from marine_dp.core.reference import make_reference


class TrajectoryNode(Node):
    """Publish the reference; see the module docstring."""

    NAME = 'trajectory'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.params = ros_io.declare_schema(self, 'trajectory')
        self.frames = ros_io.Frames(self.params)
        self.reference = make_reference(self.params)
        self.pub = self.create_publisher(MultiDOFJointTrajectory, ros_io.REFERENCE_TOPIC,
                                         ros_io.STREAM_QOS)
        self.published = 0
        self._out = None  # the outgoing message, filled again each time
        if self.params['time_mode'] == 'lockstep':
            self.create_subscription(ClockMsg, '/clock', self.on_clock, ros_io.STREAM_QOS)
        elif self.get_parameter('use_sim_time').value:
            # The simulator's clock: publish at its times, from t = 0 (its first state).
            self.period_ns = ros_io.seconds_to_ns(self.params['publish_period'])
            self._next_ns = 0
            self.create_subscription(ClockMsg, '/clock', self.on_sim_clock, ros_io.STREAM_QOS)
        else:
            self.start_ns = self.get_clock().now().nanoseconds
            self.create_timer(self.params['publish_period'], self.on_timer)
        ros_io.ParameterGuard(self, 'trajectory', self.params, make_reference,
                              self._use_reference)

    def _use_reference(self, merged, built):
        self.reference = built
        self.get_logger().info(f'reference changed: {merged["reference.type"]}')

    def publish_at(self, stamp_ns, t):
        """Publish eta_d(t) stamped ``stamp_ns``."""
        self._out = ros_io.reference_msg(self.reference(t), stamp_ns, self.frames,
                                         out=self._out)
        self.pub.publish(self._out)
        self.published += 1

    def on_clock(self, msg):
        """Lockstep: answer the simulation's step with the reference at its stamp."""
        stamp = ros_io.stamp_to_ns(msg.clock)
        self.publish_at(stamp, stamp * 1e-9)

    def on_sim_clock(self, msg):
        """
        Realtime on sim time: publish the references of the grid up to one period ahead.

        At clock t the references of the ``publish_period`` grid points up to ``t + period``
        not yet sent go out (at t = 0: those of 0 and of one period), so each one is there
        before the simulator's state of that stamp: the controller uses it exactly.
        """
        stamp, period = ros_io.stamp_to_ns(msg.clock), self.period_ns
        first = max(self._next_ns, (stamp // period) * period)  # no backlog after a jump
        last = (stamp // period + 1) * period
        for grid in range(first, last + 1, period):
            self.publish_at(grid, grid * 1e-9)
        self._next_ns = max(self._next_ns, last + period)

    def on_timer(self):
        """Realtime: publish the reference at the node clock's now."""
        now = self.get_clock().now().nanoseconds
        self.publish_at(now, (now - self.start_ns) * 1e-9)


def main(args=None):
    """Run the trajectory node."""
    return ros_io.run_node(TrajectoryNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
