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

Publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory: a point per stamp, the
desired pose as its transform, the world-frame rates as its velocity and acceleration;
the header stamp is the first point's, ``time_from_start`` each point's offset from it;
one point but for the lockstep's batch ahead).  Which stamps go out, and when (on
``/clock`` in lockstep and on sim time, on a timer on the wall clock), is
:class:`~marine_dp.runtime.trajectory.TrajectoryRuntime`, ROS-free.  With
``exit_on_simulation_done`` (the default) the node exits with code 0 when the simulator
says on ``simulation_done`` that its run is over.
"""

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from marine_dp.core.assembly import make_reference
from marine_dp.ros.diagnostics import diagnostic_array, drop_warner
from marine_dp.ros.frames import Frames
from marine_dp.ros.messages import clock_stamp, reference_output
from marine_dp.ros.parameters import declare_schema, ParameterGuard
from marine_dp.ros.qos import INPUT_QOS, STREAM_QOS
from marine_dp.ros.runner import exit_on_simulation_done, Finished, run_node
from marine_dp.ros.serialization import SerializedInput
from marine_dp.runtime.inputs import REFERENCE_TOPIC
from marine_dp.ros.endpoints import CheckedEndpoints
from marine_dp.runtime.trajectory import TrajectoryRuntime


class TrajectoryNode(CheckedEndpoints, Node):
    """Publish the reference; see the module docstring."""

    NAME = 'trajectory'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        self.params = declare_schema(self, 'trajectory')
        self.frames = Frames(self.params)
        self.reference = make_reference(self.params)
        self.runtime = TrajectoryRuntime(self.params, self.get_parameter('use_sim_time').value,
                                         self.get_clock().now().nanoseconds,
                                         drop_warner(self))
        self.pub = self.create_publisher(MultiDOFJointTrajectory, REFERENCE_TOPIC,
                                         STREAM_QOS)
        # Published serialized (the batch ahead: one output per spacing of its points).
        self._out = {(0,): reference_output(self.frames)}
        self.finished = Finished()
        exit_on_simulation_done(self)
        if self.runtime.on_clock_messages:
            self._clock_in = SerializedInput(ClockMsg)  # taken serialized
            self.create_subscription(ClockMsg, '/clock', self.on_clock, INPUT_QOS,
                                     raw=True)
        else:
            self.create_timer(self.params['publish_period'], self.on_timer)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(self.params['diagnostics_period'], self.on_diagnostics_timer)
        ParameterGuard(self, 'trajectory', self.params, make_reference,
                       self._use_reference)

    def _use_reference(self, merged, built):
        self.reference = built
        self.get_logger().info(f'reference changed: {merged["reference.type"]}')

    def publish(self, messages):
        """Publish each message: eta_d(t) at each of its points ``(stamp_ns, t)``."""
        for points in messages:
            first = points[0][0]
            offsets = tuple(stamp - first for stamp, _ in points)
            out = self._out.get(offsets)
            if out is None:
                if len(self._out) > 4:  # the lockstep's spacing changed: keep one point's
                    self._out = {(0,): self._out[(0,)]}
                out = self._out[offsets] = reference_output(self.frames, offsets)
            self.pub.publish(out(first, [self.reference(t) for _, t in points]))
            self.runtime.published += len(points)

    published = property(lambda self: self.runtime.published)

    def on_clock(self, data):
        """Publish the references the runtime names for this (serialized) /clock message."""
        stamp = self._clock_in.take(self.runtime.clock, data, clock_stamp)
        if stamp is not None:
            self.publish(self.runtime.on_clock(stamp))
            if self.runtime.diagnostics_due(stamp):
                self.publish_diagnostics(stamp)

    def on_diagnostics_timer(self):
        """Publish /diagnostics if the runtime says the timer is due one (lockstep: a stall)."""
        stamp = self.runtime.timer_diagnostics(self.get_clock().now().nanoseconds)
        if stamp is not None:
            self.publish_diagnostics(stamp)

    def publish_diagnostics(self, stamp):
        """Publish the runtime's status on /diagnostics, stamped ``stamp`` (ns)."""
        level, message, values = self.runtime.diagnostics()
        self.diag_pub.publish(diagnostic_array(self, stamp, level, message, values))

    def on_timer(self):
        """Realtime on the wall clock: the reference at now."""
        self.publish(self.runtime.on_timer(self.get_clock().now().nanoseconds))


def main(args=None):
    """Run the trajectory node."""
    return run_node(TrajectoryNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
