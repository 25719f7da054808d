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
The ``trajectory`` protocol: which stamps of eta_d to publish, and when.

* lockstep: every ``/clock`` message is answered with eta_d at its stamp, so the
  controller gets the reference of exactly the step it is answering; with
  ``lockstep_lookahead`` (the default) the references of the next ``lockstep_batch``
  steps (the stamp plus the last step between two clocks, and its multiples) go out
  ahead, in one message, whenever the next step's is not out yet.  They wait at the
  controller before their steps' states come: the reference leaves the critical path, the
  controller still waits for the exact stamp (the run stays deterministic), and one
  message in ``lockstep_batch`` steps carries them.  A stamp already sent ahead is not
  sent again, but a resent clock is answered again.
* realtime on the simulator's clock (``use_sim_time``): at clock t, the references of
  the ``publish_period`` grid up to one period ahead that were not sent yet (at t = 0:
  those of 0 and of one period), so each one is there before the state of that stamp.
  A repeated clock (the simulator sends its first state again while it waits) is
  answered again: a reference writer that matched the controller late is heard then.
* realtime on the wall clock: eta_d at the timer's now, t counted from the start.

``/diagnostics`` goes out every ``diagnostics_period`` of the node clock; in lockstep, of
the ``/clock`` stamps (:meth:`TrajectoryRuntime.diagnostics_due`), as the other nodes', and
on the timer only when ``/clock`` has stalled with messages no diagnostics has reported
(the end of the input, hostile messages last): while clocks come, a lockstep run's
diagnostics do not depend on the wall clock.
"""

from marine_dp.core import safety
from marine_dp.runtime.inputs import InputCounter, seconds_to_ns

CLOCK_TOPIC = '/clock'


class TrajectoryRuntime:
    """
    Decide the stamps to publish; every method returns the messages to publish in order.

    A message is a list of ``(stamp_ns, t)``, a point each: ``t`` (s) is the time at which
    to evaluate eta_d for the point stamped ``stamp_ns``.  Only the lockstep's batch ahead
    has more than one point.

    Parameters
    ----------
    params : dict
        Validated ``trajectory`` parameters.
    sim_time : bool
        The node runs on the simulator's ``/clock`` (realtime).
    start_ns : int, optional
        The node clock at start (realtime on the wall clock: t = 0 there).
    warn : callable, optional
        ``warn(text)`` for every dropped ``/clock`` (see :class:`InputCounter`).

    """

    def __init__(self, params, sim_time, start_ns=0, warn=None):
        self.lockstep = params['time_mode'] == 'lockstep'
        self.sim_time = sim_time
        self.period_ns = seconds_to_ns(params['publish_period'])
        self.start_ns = start_ns
        self._next_ns = 0
        self.lookahead = params['lockstep_lookahead']
        self.batch = params['lockstep_batch']
        self._last_clock_ns = None  # the last clock stamp; lockstep: and the last sent
        self._sent_ns = None
        self.clock = InputCounter(CLOCK_TOPIC, warn)  # what came on /clock, drops by reason
        self.published = 0
        self._diag_ns = seconds_to_ns(params['diagnostics_period'])
        self._next_diag_ns = 0
        self._reported = 0  # the /clock messages counted in the last diagnostics returned
        self._at_tick = 0   # and at the timer's last call

    def diagnostics_due(self, stamp):
        """Lockstep: return True if the ``/clock`` stamped ``stamp`` is due a diagnostics."""
        if not self.lockstep or stamp < self._next_diag_ns:
            return False
        self._next_diag_ns = stamp + self._diag_ns
        return True

    def timer_diagnostics(self, now):
        """
        Return the stamp (ns) of the timer's diagnostics at node-clock ``now``, or None.

        Realtime: ``now``.  Lockstep: the last clock's stamp (0 before one), and only when
        no ``/clock`` came since the last call and some are unreported.
        """
        if not self.lockstep:
            return now
        seen, self._at_tick = self._at_tick, self._seen()
        if self._at_tick != seen or self._at_tick == self._reported:
            return None
        return self._last_clock_ns or 0

    def _seen(self):
        """Return the /clock messages taken or dropped so far."""
        return self.clock.received + self.clock.total_dropped()

    def diagnostics(self):
        """
        Return ``(level, message, [(key, value)])``: WARN once a /clock was dropped.

        What it returns is taken as reported (see :meth:`timer_diagnostics`).
        """
        level, message = safety.OK, 'publishing'
        self._reported = self._seen()
        if self.clock.total_dropped():
            level, message = safety.WARN, 'dropped bad /clock messages'
        return level, message, self.clock.status_values() + [
            ('references published', str(self.published)),
            ('time mode', 'lockstep' if self.lockstep else 'realtime')]

    @property
    def on_clock_messages(self):
        """Return True if the node subscribes to ``/clock`` (else it runs a timer)."""
        return self.lockstep or self.sim_time

    def on_clock(self, stamp):
        """Answer a ``/clock`` message stamped ``stamp`` (decoded and valid)."""
        self.clock.received += 1
        if self.lockstep:
            return self._lockstep(stamp)
        period = self.period_ns
        last = (stamp // period + 1) * period
        if stamp == self._last_clock_ns:  # a resent clock (the first state's): answered again
            first = (stamp // period) * period
        else:
            first = max(self._next_ns, (stamp // period) * period)  # no backlog after a jump
        self._last_clock_ns = stamp
        self._next_ns = max(self._next_ns, last + period)
        return [[(grid, grid * 1e-9)] for grid in range(first, last + 1, period)]

    def _lockstep(self, stamp):
        last, sent = self._last_clock_ns, self._sent_ns
        out = []
        if sent is None or stamp > sent or stamp == last:  # new, or a resent clock
            out.append([stamp])
        if self.lookahead and last is not None and stamp > last:
            step = stamp - last
            if sent is None or stamp + step > sent:  # the next step's is not out yet
                out.append([stamp + j * step for j in range(1, self.batch + 1)])
        if last is None or stamp > last:
            self._last_clock_ns = stamp
        if out:
            newest = out[-1][-1]
            self._sent_ns = newest if sent is None else max(sent, newest)
        return [[(s, s * 1e-9) for s in message] for message in out]

    def on_timer(self, now):
        """Answer the realtime timer at node-clock ``now``."""
        return [[(now, (now - self.start_ns) * 1e-9)]]
