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
The ``dp_controller`` protocol: which odometry to answer, with which reference, when.

* lockstep: each odometry stamp is answered with one wrench of the same stamp, once
  the reference of that stamp has arrived (or at once with ``require_reference`` off:
  the first pose held).  A repeated odometry stamp (the simulator's resend) gets the
  same wrench again, not a second controller step; so does, in realtime with the odometry
  trigger, a repeat of the last odometry answered (the first state, sent again); a repeat
  of the odometry waiting for the first reference, or of a reference held, is ignored.
* realtime, ``realtime_trigger: odometry``: the law runs on each fresh odometry, with the
  reference of its stamp (or the latest before it, extrapolated to it), and the wrench
  carries the odometry's stamp; the steps run on an extrapolated reference are counted
  and each /diagnostics report names those since the one before (up to
  EXTRAPOLATED_KEPT; a replay needs them).  It waits
  up to ``input_timeout`` for the first reference (then answers the odometry that waited);
  with none by then it holds the first pose (station keeping) with a WARN status.
  ``realtime_trigger: timer`` runs it on the node's timer at ``control_period`` instead.
* realtime watchdog: odometry or a reference older than ``input_timeout`` on the node
  clock is lost: a zero wrench and an ERROR status until it returns.  One stamped more
  than ``input_timeout`` ahead of the node clock is dropped ('stamp_future'), so one bogus
  stamp cannot make every later input look old.
* wrench stamps never go backwards: the watchdog's zero wrench carries the node clock, a
  step the odometry's stamp, which can be older; a stamp is raised to the last one sent
  (:meth:`_stamp`), so the simulator never drops a wrench as out of order.
* ``feedforward.enabled``: the state estimator's ``estimate/feedforward`` (its estimate of
  the environment wrench, body FRD) is taken off the command.  In lockstep a step waits for
  the feedforward of its own stamp, as for its reference; in realtime the latest is used,
  and one older than ``feedforward.timeout`` (or none yet) is not: the law alone, WARN.
* ``snapshot.file``: the adaptive estimates are written there every ``snapshot.period``
  (atomically, :mod:`marine_dp.runtime.snapshot`), and resumed at start when the snapshot
  there is of this vessel and configuration: a controller restarted after a crash goes on
  from what it had learned.  :attr:`ControllerRuntime.snapshot_message` says what it did.
* ``actuation_feedback``: the allocator's achieved wrench of a command (same stamp) goes
  to the supervisor's anti-windup; in lockstep a step is answered only once the achieved
  wrench of the step before has come, so the estimates see the same history as offline.

Every step goes through the safety :class:`~marine_dp.core.safety.Supervisor`.
"""

import numpy as np

from marine_dp.core import safety
from marine_dp.core.assembly import make_supervisor
from marine_dp.core.reference import ReferenceBuffer, Setpoint
from marine_dp.runtime.inputs import (
    ACHIEVED_TOPIC, FEEDFORWARD_TOPIC, format_stamp_pairs, InputCounter, ODOM_TOPIC,
    REFERENCE_TOPIC, seconds_to_ns)
from marine_dp.runtime.snapshot import SnapshotKeeper

_HOUR_NS = 3600 * 10 ** 9
#: Realtime: each /diagnostics report names the steps without the reference of their own
#: stamp since the one before (at most this many), each as ``stamp<-reference stamp`` (ns),
#: under EXTRAPOLATED_KEY; ``references extrapolated`` counts them all.
EXTRAPOLATED_KEPT = 1000
EXTRAPOLATED_KEY = 'extrapolated references since the last report (stamp<-reference, ns)'
_COMMANDS_KEPT = 64  # commands waiting for their achieved wrench (realtime: no allocator)


class ControllerRuntime:
    """
    The controller's protocol around a :class:`~marine_dp.core.safety.Supervisor`.

    Parameters
    ----------
    params : dict
        Validated ``dp_controller`` parameters.
    warn : callable, optional
        ``warn(text)`` for every dropped input (see :class:`InputCounter`).

    Every ``on_*`` method returns a list of events: ``('wrench', stamp_ns, tau)`` (tau:
    body-frame FRD wrench, shape (3,)), ``('tuning', stamp_ns)`` (publish the last
    step's z1, z2, d_hat, theta_hat and Fourier weights), ``('diagnostics', stamp_ns)``
    and ``('log', level, message)``.

    """

    def __init__(self, params, warn=None, error=None):
        self.params = params
        self.supervisor = make_supervisor(params)
        self.snapshot = SnapshotKeeper(params)
        #: ``(outcome, line)``: what the start did with ``snapshot.file``, for the log.
        self.snapshot_message = self.snapshot.resume(self.supervisor)
        self.lockstep = params['time_mode'] == 'lockstep'
        self.odom = InputCounter(ODOM_TOPIC, warn, error)
        self.ref = InputCounter(REFERENCE_TOPIC, warn, error)
        self.achieved = InputCounter(ACHIEVED_TOPIC, warn, error)
        self.ff_input = InputCounter(FEEDFORWARD_TOPIC, warn, error)
        self.use_feedforward = params['feedforward.enabled']
        self.pending_ff = {}        # lockstep: stamp_ns -> feedforward
        self.latest_ff = None       # realtime: (stamp_ns, feedforward)
        self.ff_missing = 0         # realtime: steps without a fresh feedforward
        self._ff_timeout_ns = seconds_to_ns(params['feedforward.timeout'])
        self.feedback = params['actuation_feedback']
        self.commanded = {}         # feedback: stamp_ns -> the tau commanded with it
        self.reported_ns = None     # feedback: the stamp of the last achieved wrench used
        self.steps = 0
        self.first_pose = None
        self.ever_referenced = False
        self.latest_odom = None     # (stamp_ns, eta, nu)
        self.first_odom_ns = None   # realtime: when the first odometry came (node clock)
        self.pending_odom = None    # realtime: an odometry stamp waiting for the first reference
        self.latest_ref_ns = None   # the newest reference's stamp (for the timeout)
        self.realtime_refs = ReferenceBuffer()  # realtime: by stamp, the exact one if it came
        self.pending_refs = {}      # lockstep: stamp_ns -> reference
        self.last_answer = None     # (stamp_ns, tau) of the last odometry answered
        self.last_step_ns = None    # realtime: the stamp of the last step (for dt)
        self.last_sent_ns = None    # realtime: the stamp of the last wrench sent
        self.extrapolated = 0       # realtime: steps without the reference of their stamp
        self.extrapolated_from = []  # realtime: (stamp, reference stamp used) of those since
        #                              the last diagnostics report
        self.status = (safety.OK, 'starting')
        self._worst = None          # the worst status since the last diagnostics report
        self._reported_drops = 0
        self._timeout_ns = seconds_to_ns(params['input_timeout'])
        self._diag_ns = seconds_to_ns(params['diagnostics_period'])
        self._next_diag_ns = 0

    @property
    def controller(self):
        """Return the supervised AdaptiveController."""
        return self.supervisor.controller

    def use(self, built):
        """Take the gains and limits of a Supervisor built from new parameters."""
        self.controller.retune(built.controller)
        self.supervisor.limits = self.supervisor.health.limits = built.limits
        self._timeout_ns = seconds_to_ns(self.params['input_timeout'])

    # --- inputs ------------------------------------------------------------------------

    def on_odom(self, stamp, eta, nu, now):
        """Take a decoded odometry (NED pose, FRD velocity) stamped ``stamp`` at ``now``."""
        if self.last_answer is not None and stamp == self.last_answer[0]:
            # The simulator resent this step (realtime: its first state, for a recorder).
            return [('wrench', self._stamp(stamp), self.last_answer[1])]
        if stamp == self.pending_odom:
            return []  # the first state again, still waiting for its reference
        if not self.odom.accept_stamp(stamp, latest_ns=self._latest(now),
                                      now_ns=self._clock(now)):
            return []
        if self.first_pose is None:
            self.first_pose = eta.copy()
        self.latest_odom = (stamp, eta, nu)
        if self.lockstep:
            return self._answer_lockstep()
        if self.params['realtime_trigger'] != 'odometry':
            return []
        if self.first_odom_ns is None:
            self.first_odom_ns = now
        if self.ever_referenced or now - self.first_odom_ns > self._timeout_ns:
            return self._realtime_step(now, stamp)
        self.pending_odom = stamp  # answered when the first reference comes
        return []

    def on_reference(self, stamp, ref, now):
        """Take a decoded reference ``(eta_d, eta_d_dot, eta_d_ddot)`` stamped ``stamp``."""
        if self.lockstep and self.last_answer is not None and stamp == self.last_answer[0]:
            return []  # the repeat of a step already answered
        if stamp in (self.pending_refs if self.lockstep else self.realtime_refs):
            return []  # the repeat of one held (the trajectory answered a resent clock)
        if not self.ref.accept_stamp(stamp, latest_ns=self._latest(now),
                                     now_ns=self._clock(now)):
            return []
        self.ever_referenced = True
        self.latest_ref_ns = stamp
        if self.lockstep:
            self.pending_refs[stamp] = ref
            return self._answer_lockstep()
        self.realtime_refs.add(stamp, ref)
        if self.pending_odom is None:
            return []
        pending, self.pending_odom = self.pending_odom, None
        return self._realtime_step(now, pending)

    def on_feedforward(self, stamp, tau_ff, now):
        """Take the estimator's feedforward wrench (body FRD) stamped ``stamp``."""
        if not self.use_feedforward:
            return []
        if self.lockstep and self.last_answer is not None and stamp <= self.last_answer[0]:
            return []  # the repeat of a step already answered
        if stamp in self.pending_ff:
            return []
        if not self.ff_input.accept_stamp(stamp, latest_ns=self._latest(now),
                                          now_ns=self._clock(now)):
            return []
        ff = np.array(tau_ff, float)
        if self.lockstep:
            self.pending_ff[stamp] = ff
            return self._answer_lockstep()
        self.latest_ff = (stamp, ff)
        return []

    def on_achieved(self, stamp, achieved, now):
        """
        Take the achieved wrench (body FRD) of the command stamped ``stamp``.

        Without ``actuation_feedback``, or for a stamp this runtime did not command (a
        watchdog zero, or one already reported: a resend), it changes nothing.
        """
        if not self.feedback or not self.achieved.accept_stamp(stamp, allow_equal=True):
            return []
        if self.reported_ns is not None and stamp <= self.reported_ns:
            return []  # the allocator's answer to a resent command: already used
        commanded = self.commanded.pop(stamp, None)
        if commanded is None:
            return []
        for old in [s for s in self.commanded if s < stamp]:
            del self.commanded[old]
        self.supervisor.report_actuation(commanded, achieved)
        self.reported_ns = stamp
        return self._answer_lockstep() if self.lockstep else []

    def on_timer(self, now):
        """Realtime timer: run a step (timer trigger), or only watch the inputs' age."""
        if self.params['realtime_trigger'] == 'timer':
            return self._realtime_step(now, now)
        return self._lost(now) or []

    def _clock(self, now):
        """Realtime: the node clock ``now`` the input stamps must lie near (lockstep: None)."""
        return None if self.lockstep else now

    def _latest(self, now):
        """Realtime: the latest plausible input stamp at node-clock ``now`` (lockstep: None)."""
        return None if self.lockstep else now + self._timeout_ns

    def stop(self, now):
        """
        Return the events of stopping (lifecycle deactivate): a zero wrench in realtime.

        Stamped as every realtime wrench (never before the last one sent); in lockstep
        nothing (the simulator waits for the answer of its step).  The next step after a
        restart counts its dt afresh.
        """
        self.last_step_ns = None
        if self.lockstep:
            return []
        return [('wrench', self._stamp(now), np.zeros(3))]

    def hold_reference(self):
        """Return a reference that holds the first pose received."""
        return Setpoint(self.first_pose)(0.0)

    # --- lockstep ----------------------------------------------------------------------

    def _answer_lockstep(self):
        if self.latest_odom is None:
            return []
        stamp, eta, nu = self.latest_odom
        if self.last_answer is not None and stamp <= self.last_answer[0]:
            return []
        if (self.feedback and self.last_answer is not None
                and self.reported_ns != self.last_answer[0]):
            return []  # the achieved wrench of the step before first (anti-windup)
        ff = None
        if self.use_feedforward:
            ff = self.pending_ff.get(stamp)
            if ff is None:
                return []  # the feedforward of this step is still on its way
        if self.params['require_reference']:
            ref = self.pending_refs.pop(stamp, None)
            if ref is None:
                return []
            for old in [s for s in self.pending_refs if s < stamp]:
                del self.pending_refs[old]
        else:
            ref = self.hold_reference()
        for old in [s for s in self.pending_ff if s <= stamp]:
            del self.pending_ff[old]
        self.status = (safety.OK, 'tracking')
        events = self._control(stamp, eta, nu, ref, self.params['control_period'], ff)
        self.last_answer = (stamp, events[0][2])
        if stamp >= self._next_diag_ns:
            events.append(('diagnostics', stamp))
            self._next_diag_ns = stamp + self._diag_ns
        return events

    # --- realtime ----------------------------------------------------------------------

    def _lost(self, now):
        """If an input is older than the timeout, return the zero-wrench events."""
        timeout = self._timeout_ns
        lost = []
        if self.latest_odom is None or now - self.latest_odom[0] > timeout:
            lost.append('odometry')
        if self.ever_referenced and now - self.latest_ref_ns > timeout:
            lost.append('reference')
        if not lost:
            return None
        hint = ''
        if self.latest_odom is not None and abs(now - self.latest_odom[0]) > _HOUR_NS:
            hint = (f' (odometry stamped {abs(now - self.latest_odom[0]) * 1e-9:.3g} s away '
                    "from this node's clock: with vessel_sim publishing /clock, run every "
                    'node with use_sim_time:=true)')
        self.status = (safety.ERROR, f'no {" or ".join(lost)} within '
                                     f'{self.params["input_timeout"]} s: zero wrench' + hint)
        self.last_step_ns = None
        return [('wrench', self._stamp(now), np.zeros(3))]

    def _realtime_step(self, now, stamp):
        lost = self._lost(now)
        if lost is not None:
            return lost
        _, eta, nu = self.latest_odom
        if self.ever_referenced:
            ref, used = self.realtime_refs.at(stamp)
            if used != stamp:
                self.extrapolated += 1
                if len(self.extrapolated_from) < EXTRAPOLATED_KEPT:
                    self.extrapolated_from.append((stamp, used))
            self.status = (safety.OK, 'tracking')
        else:
            ref = self.hold_reference()
            self.status = (safety.WARN, 'no reference yet: holding the first pose')
        ff = None
        if self.use_feedforward:
            latest = self.latest_ff
            if latest is not None and now - latest[0] <= self._ff_timeout_ns:
                ff = latest[1]
            else:
                self.ff_missing += 1
                if self.status[0] == safety.OK:
                    self.status = (safety.WARN, 'no feedforward within feedforward.timeout '
                                                f"{self.params['feedforward.timeout']} s: "
                                                'the law alone')
        period = self.params['control_period']
        last = self.last_step_ns
        dt = period if last is None else (stamp - last) * 1e-9
        self.last_step_ns = stamp
        events = self._control(stamp, eta, nu, ref, min(max(dt, 0.0), 5.0 * period), ff)
        if self.params['realtime_trigger'] == 'odometry':
            self.last_answer = (stamp, events[0][2])  # a repeat of it gets the same wrench
        return events

    # --- the step ----------------------------------------------------------------------

    def _stamp(self, stamp):
        """Return the stamp of the next wrench: ``stamp``, or the last sent if that is later."""
        if self.lockstep:
            return stamp  # one answer per odometry stamp, in order
        if self.last_sent_ns is not None and stamp < self.last_sent_ns:
            stamp = self.last_sent_ns
        self.last_sent_ns = stamp
        return stamp

    def _control(self, stamp, eta, nu, ref, dt, ff=None):
        sup = self.supervisor
        tau = sup.step(dt, eta, nu, ref, feedforward=ff)
        events = [('wrench', self._stamp(stamp), tau)]
        if self.feedback:
            self.commanded[stamp] = tau
            if len(self.commanded) > _COMMANDS_KEPT:
                del self.commanded[next(iter(self.commanded))]
        if sup.level != safety.OK:
            self.status = (sup.level, sup.message)
            if self._worst is None or self.status[0] > self._worst[0]:
                self._worst = self.status  # a one-sample ERROR still reaches /diagnostics
            events.append(('log', sup.level, sup.message))
        if self.steps % self.params['tuning_decimation'] == 0 and self.controller.last:
            events.append(('tuning', stamp))
        self.steps += 1
        failed = self.snapshot.after_step(self.controller, stamp, self.steps)
        if failed:
            events.append(('log', safety.WARN, failed))
        return events

    def diagnostics(self):
        """
        Return ``(level, message, [(key, value)])``: the worst status since the last call.

        A drop of a bad input since the last call makes an OK status a WARN.
        """
        level, message = self.status
        if self._worst is not None and self._worst[0] > level:
            level, message = self._worst[0], f'{self._worst[1]} (since the last report)'
        self._worst = None
        drops = (self.odom.total_dropped() + self.ref.total_dropped()
                 + self.achieved.total_dropped() + self.ff_input.total_dropped())
        if level == safety.OK and drops > self._reported_drops:
            level, message = safety.WARN, 'dropped bad input messages'
        self._reported_drops = drops
        feedback = self.achieved.status_values() if self.feedback else []
        if self.use_feedforward:
            feedback += self.ff_input.status_values()
            if not self.lockstep:
                feedback.append(('steps without feedforward', str(self.ff_missing)))
        values = self.odom.status_values() + self.ref.status_values() + feedback + [
            ('controller steps', str(self.steps)), *self.supervisor.status_values(),
            ('harmonics', str(self.controller.gains.h)),
            ('time mode', self.params['time_mode']), *self.snapshot.status_values()]
        if not self.lockstep:
            values += [('references extrapolated', str(self.extrapolated)),
                       (EXTRAPOLATED_KEY, format_stamp_pairs(self.extrapolated_from))]
            self.extrapolated_from = []  # named: the next report names the ones after these
        if self.controller.last is not None:
            values.append(('|z1|', f'{np.linalg.norm(self.controller.last.z1):.6g}'))
        return level, message, values
