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
Managed (lifecycle) nodes: what ``dp_controller`` and ``thrust_allocator`` share.

The states are rclpy's (lifecycle_msgs), so ``ros2 lifecycle get|set|list`` and any
lifecycle manager work through the node's ``~/change_state``, ``~/get_state`` and
related services:

* unconfigured: parameters only (declared, validated, settable); nothing subscribed.
* configure: the node builds its runtime from its parameters (a bad one fails the
  transition with the reason logged) and creates its subscriptions and publishers;
  cleanup releases them, and a later configure starts afresh (estimates at their
  initial values).
* inactive: inputs are taken off the wire and dropped, counted under 'inactive'; nothing
  is computed and no command goes out.  On deactivate in realtime the node publishes one
  safe command first (zero wrench, zero thrust), so the thrusters do not hold its last
  one; in lockstep it publishes nothing (the simulator waits, and resends its state).
* active: the node runs as an unmanaged one would.
* shutdown: as deactivate, then release; the process ends with exit code 0.

With ``autostart`` (the default) the node configures and activates itself at start, so
``ros2 run`` and the launch-free tests see an ordinary node; a bad parameter then stops
it at start with the reason (exit code 2).
"""

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from marine_dp.core.errors import ConfigError
from marine_dp.ros.endpoints import CheckedEndpoints

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE

#: The drop reason of inputs that come while the node is not active.
INACTIVE = 'inactive'


class ManagedNode(CheckedEndpoints, LifecycleNode):
    """
    A lifecycle node built on configure and commanding only while active.

    A subclass declares its parameters (``self.params``) and ``self.finished`` in its
    ``__init__``, then calls :meth:`autostart`; it implements :meth:`configure` (building
    ``self.runtime`` and handing each subscription, lifecycle publisher and timer it makes
    to :meth:`made`) and :meth:`safe_command`.
    """

    def __init__(self, name, **kwargs):
        super().__init__(name, **kwargs)
        self.active = False
        self.configured = False
        self.runtime = None
        self._made = []  # what configure made: (kind, entity)
        self._configure_error = None
        # rclpy 7.1.6 (Jazzy wheels here) raises in the executor, killing the node, when
        # change_state asks for a transition the current state does not have (ros2/rclpy
        # issue 1209, fixed upstream by PR 1319): refuse it with success = False instead.
        service = getattr(self, '_service_change_state', None)
        if service is not None:
            service.callback = self._refusing_unavailable(service.callback)

    def _refusing_unavailable(self, change_state):
        def callback(request, response):
            available = {t[0]: t[1] for t in self._state_machine.available_transitions}
            wanted = request.transition
            if (wanted.label and wanted.label not in available.values()) or (
                    not wanted.label and wanted.id not in available):
                self.get_logger().warning(
                    f'lifecycle: no transition {wanted.label or wanted.id} from state '
                    f'{self._state_machine.current_state[1]!r}: refused')
                response.success = False
                return response
            return change_state(request, response)
        return callback

    def autostart(self):
        """With ``autostart``: configure and activate now; ConfigError if configure fails."""
        if not self.params['autostart']:
            return
        if self.trigger_configure() != SUCCESS:
            raise self._configure_error or ConfigError('autostart', 'configure failed')
        self.trigger_activate()

    # --- what a subclass provides ------------------------------------------------------

    def configure(self):
        """Build the runtime, subscriptions, publishers and timers (ConfigError if bad)."""
        raise NotImplementedError

    def made(self, kind, entity):
        """Keep ``entity`` ('publisher', 'subscription' or 'timer') for release; return it."""
        self._made.append((kind, entity))
        return entity

    def release(self):
        """Destroy what :meth:`configure` made; the runtime (and its state) goes with it."""
        for kind, entity in reversed(self._made):
            if kind == 'publisher':
                self.destroy_lifecycle_publisher(entity)
            elif kind == 'subscription':
                self.destroy_subscription(entity)
            else:
                self.destroy_timer(entity)
        self._made = []
        self.runtime = None

    def safe_command(self):
        """Publish the safe command before the publishers stop (deactivate, shutdown)."""
        raise NotImplementedError

    # --- the transitions ---------------------------------------------------------------

    def on_configure(self, state):
        """Build from the current parameters; FAILURE (reason logged) if one is bad."""
        try:
            self.configure()
        except ConfigError as exc:
            self._configure_error = exc
            self.get_logger().error(f'cannot configure: {exc}')
            self.release()
            return FAILURE
        self.configured = True
        return SUCCESS

    def on_activate(self, state):
        """Enable the lifecycle publishers; inputs are used from now on."""
        result = super().on_activate(state)
        self.active = result == SUCCESS
        return result

    def on_deactivate(self, state):
        """Publish the safe command, then stop using inputs and publishing."""
        self.safe_command()
        self.active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Release everything configure made."""
        self.release()
        self.configured = False
        return SUCCESS

    def on_shutdown(self, state):
        """Safe command if active, release, and end the process (exit code 0)."""
        if self.active:
            self.safe_command()
            self.active = False
        if self.configured:
            self.release()
            self.configured = False
        self.finished.set()
        return SUCCESS

    def on_error(self, state):
        """Release what there is after a transition raised: back to unconfigured."""
        self.active = False
        if self.configured:
            self.release()
            self.configured = False
        return SUCCESS

    def drop_inactive(self, counter):
        """If not active, count one input on ``counter`` as dropped and return True."""
        if self.active:
            return False
        counter.drop(INACTIVE, 'the node is not active (lifecycle)')
        return True
