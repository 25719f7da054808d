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
The ``thrust_allocator`` protocol: each wrench command answered with one thruster command.

Every decoded wrench (body FRD) stamped t is allocated (:mod:`marine_dp.core.allocation`)
and answered with the thruster command and the wrench those thrusters produce, both stamped
t, so a lockstep loop through the allocator stays the same loop.  A wrench whose stamp goes
backwards is dropped and counted; an allocation the solver cannot solve keeps the previous
command (the last safe one) with an ERROR status.
"""

from marine_dp.core import safety
from marine_dp.core.assembly import allocator_from_params, layout_from_params
from marine_dp.core.errors import ConfigError
from marine_dp.runtime.inputs import InputCounter, WRENCH_TOPIC


class AllocatorRuntime:
    """
    The allocator's protocol; ``on_wrench`` returns events.

    ``('command', stamp_ns, allocation)`` (an :class:`~marine_dp.core.allocation.Allocation`:
    per thruster its thrust and angle), ``('achieved', stamp_ns, tau)``, ``('log', level,
    message)`` and, after the first allocation, ``('diagnostics', stamp_ns)`` (so that a
    recording of even a short run has the limits; the node's timer publishes the rest).
    """

    def __init__(self, params, warn=None, error=None):
        thrusters = layout_from_params(params)
        if not thrusters:
            raise ConfigError('thrusters.names', 'the allocator needs at least one thruster')
        self.allocator = allocator_from_params(thrusters, params)
        self.wrench = InputCounter(WRENCH_TOPIC, warn, error)
        self.lockstep = params['time_mode'] == 'lockstep'
        self.allocations = self.failures = self.saturated = 0
        self.last = None
        self.status = (safety.OK, 'waiting for a wrench')

    @property
    def names(self):
        """Return the thruster names, in the layout's order."""
        return [t.name for t in self.allocator.thrusters]

    def on_wrench(self, stamp, tau, now=None):
        """Allocate a decoded wrench command stamped ``stamp`` (``now``: the node clock)."""
        clock = None if self.lockstep else now
        if not self.wrench.accept_stamp(stamp, allow_equal=True, now_ns=clock):
            return []
        result = self.allocator.allocate(tau)
        self.allocations += 1
        self.last = result
        events = [('command', stamp, result), ('achieved', stamp, result.achieved)]
        if self.allocations == 1:
            events.append(('diagnostics', stamp))
        if not result.ok:
            self.failures += 1
            self.status = (safety.ERROR, 'allocation failed: holding the last safe command')
            events.append(('log', safety.ERROR, self.status[1]))
            return events
        residual = float(sum(abs(r) for r in result.residual))
        if residual > 1e-6 * max(1.0, float(sum(abs(t) for t in tau))):
            self.saturated += 1
            self.status = (safety.WARN, 'wrench beyond the thrusters: best effort, heading '
                                        'first')
        else:
            self.status = (safety.OK, 'allocating')
        return events

    def diagnostics(self):
        """Return ``(level, message, [(key, value)])``."""
        level, message = self.status
        if level == safety.OK and self.wrench.total_dropped():
            level, message = safety.WARN, 'dropped bad wrench messages'
        values = self.wrench.status_values() + [
            ('allocations', str(self.allocations)), ('failed allocations', str(self.failures)),
            ('beyond reach', str(self.saturated)), ('solver', self.allocator.solver)]
        for t in self.allocator.thrusters:  # the limits, for the report of a bag
            low, high = t.thrust_range
            values += [(f'f_min {t.name} (N)', repr(low)), (f'f_max {t.name} (N)', repr(high))]
        if self.last is not None:
            values += [(f'thrust {n} (N)', f'{f:.6g}')
                       for n, f in zip(self.names, self.last.thrust)]
        return level, message, values
