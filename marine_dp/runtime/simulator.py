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
The ``vessel_sim`` protocol: when to integrate, what to publish, when the run starts and ends.

* lockstep: the simulator is the clock.  It publishes the state of step k stamped
  ``t_k = k * step_period`` and advances to step k+1 only when the wrench stamped ``t_k``
  has arrived.  If none comes within ``lockstep_resend_timeout`` wall seconds it sends
  the same state again (liveness only: a repeat is identical).
* realtime with ``publish_clock``: a steady wall-clock tick advances the plant by
  ``step_period``; the state of step k is stamped ``k * step_period`` and ``/clock``
  carries it.  The first state waits (``first_answer_timeout``) for its wrench, and
  then for every recorder to have written it (below), so the run starts as in lockstep;
  a later step whose wrench does not answer the previous state is counted as late, with
  the achieved real-time factor, and each /diagnostics report names those since the one
  before (up to HELD_KEPT) with the stamp of the wrench they were integrated with (a
  replay needs them).  At the duration the run ends
  once the last state has its answer (up to LAST_ANSWER_TIMEOUT), so the controller,
  told the run is done, has answered every state first.
* realtime watchdog (``wrench_timeout``, the actuators' own): a step whose last wrench is
  older than that is integrated with zero wrench (zero thrust, angles held), ERROR on
  /diagnostics and in the log, until a fresh one comes; the next report after it says so.
* realtime without ``publish_clock``: the same tick, stamped with the node clock.

Both start only once the loop is connected (the node says so from the ROS graph) and
has stayed so for START_SETTLE wall seconds.

* recorders (with ``publish_clock``; in realtime at the first state alone): a marine_dp
  recorder reports the stamp through which it has written the loop (``/clock``, odometry,
  wrench; ``on_recorder_progress``).  The lockstep simulator publishes no state more than
  ``recorder_window`` steps ahead of the slowest recorder it has heard of, and ends the
  run only once every one has written the last step: a recorder in another process
  cannot fall behind by more than its history holds and lose messages.  One that holds a
  step for over ``recorder_timeout`` wall seconds is left behind with an ERROR (and waited
  for again from its next report).  No state after the first goes out before every
  recorder has written the first step (a recorder reports no progress before it has a
  message on each topic it waits for): while one has not, the first step is sent again
  every ``lockstep_resend_timeout``, so that the answer of a publisher that matched the
  recorder only after its first message reaches the bag.  Realtime holds its first state
  alike (it cannot hold a later one): once the controller has answered it, until every
  recorder has written it, sent again every ``lockstep_resend_timeout``, for at most
  ``recorder_timeout`` from the start.
"""

import numpy as np

from marine_dp.core import safety
from marine_dp.core.assembly import (actuators_from_params, make_sea, make_sensors,
                                     vessel_from_params)
from marine_dp.core.errors import ConfigError, PlantDiverged
from marine_dp.core.model import VesselSimulator
from marine_dp.runtime.inputs import (
    format_stamp_pairs, InputCounter, seconds_to_ns, WRENCH_TOPIC)
from marine_dp.runtime.recorders import RecorderProgress

#: The documented real-time factor below which the realtime simulator reports WARN.
MIN_REAL_TIME_FACTOR = 0.95

#: The first words of the simulator's log line when its run starts (the loop is connected).
STARTED = 'loop connected, run started'

#: Realtime: each /diagnostics report names the late steps since the one before (at most
#: this many), each as ``stamp<-applied`` (ns; the stamp of the wrench the plant held,
#: ``none`` before the first), under HELD_KEY; ``late wrenches`` counts them all.
HELD_KEPT = 1000
HELD_KEY = 'held wrenches since the last report (stamp<-applied, ns)'

#: The topic kind each sensor's Measurement is published as (sensors/gnss, sensors/imu:
#: compass and gyro, sensors/velocity, sensors/wave_elevation, sensors/wind), as sensors/step
#: counts them.
SENSOR_TOPIC_KINDS = {'gnss': 'gnss', 'compass': 'imu', 'velocity': 'velocity', 'wave': 'wave',
                      'wind': 'wind'}


def build_simulator(p):
    """Build the VesselSimulator (with its sea, if any) of validated ``vessel_sim`` params."""
    params, eta0, nu0, disturbance = vessel_from_params(p)
    return VesselSimulator(params, eta0, nu0, disturbance, p['integration_step'],
                           sea=make_sea(p, params))


class SimulatorRuntime:
    """
    The simulator's protocol around a :class:`~marine_dp.core.model.VesselSimulator`.

    Built from validated ``vessel_sim`` parameters ``params``; ``warn(text)``, if
    given, is told of every dropped wrench.  ``tick`` and ``on_wrench`` return lists of
    events, to be published in order: ``('clock', stamp_ns)``, ``('disturbance',
    stamp_ns, d)`` (the lumped disturbance, body FRD), ``('odom', stamp_ns, eta, nu)``,
    ``('diagnostics', stamp_ns)``, ``('log', level, message)`` and ``('done', message)``
    (the run reached ``duration``); with a sea ``('environment', stamp_ns, wind, drift,
    current_force, current_ne, elevation)`` every ``disturbance_decimation`` steps, with sensors
    ``('ground_truth', stamp_ns, eta, nu)`` every step and ``('measurement', stamp_ns,
    Measurement)`` as they are delivered (stamped with the time they were taken), in
    lockstep then ``('sensor_step', stamp_ns, {kind: messages so far})``, with
    thrusters ``('thrusters', stamp_ns, thrusts, angles, applied_tau)``.  Wall
    times are steady-clock ns; ``clock_now`` is the node clock (the stamps in realtime
    without ``publish_clock``).
    """

    LAST_ANSWER_TIMEOUT = 1.0   # wall s that realtime waits for the answer to the last state
    START_SETTLE = 0.25         # wall s the loop stays connected before the first state
    CLOCK_REPEAT = 0.1          # wall s between repeats of /clock(0) while waiting

    def __init__(self, params, warn=None, error=None):
        p = self.params = params
        self.sim = build_simulator(p)
        self.sensors = make_sensors(p)
        self.published = {kind: 0 for kind in SENSOR_TOPIC_KINDS.values()}
        self.actuators = actuators_from_params(p)
        self.period_ns = seconds_to_ns(p['step_period'])
        if self.period_ns <= 0:
            raise ConfigError('step_period', 'rounds to zero nanoseconds')
        self.lockstep = p['time_mode'] == 'lockstep'
        self.sim_clock = self.lockstep or p['publish_clock']
        self.end_ns = seconds_to_ns(p['duration']) if p['duration'] > 0 else None
        self.wrench = InputCounter(WRENCH_TOPIC, warn, error)
        self.tau = np.zeros(3)
        self.k = 0
        self.started = False
        self.done = False
        self.late_wrenches = 0        # realtime: steps integrated without the answer to the last
        self.held = []                # realtime: (stamp, stamp of the wrench applied) of
        #                               those since the last diagnostics report
        self.timed_out = 0            # realtime: steps integrated at zero (wrench_timeout)
        self.timeouts = 0             # realtime: times the watchdog acted
        self._lost_since_ns = None    # realtime: the stamp at which the watchdog acted
        self._timeout_report = None   # the last timeout, for the next diagnostics
        self._watch_start_ns = None   # the first stamp the watchdog saw
        self.overruns = 0             # realtime: ticks that came over 1.5 periods after the last
        self._last_tick_ns = None
        self._end_wall_ns = None      # realtime: when the duration was reached
        self.last_wrench_ns = None
        self.wall_started_ns = self.wall_done_ns = None
        self.sent_wall_ns = None      # lockstep: when the current state went out
        self._clock_sent_ns = None    # realtime: when /clock(0) last went out
        self._connected_since = None  # wall ns since when the start gate has held
        self._diag_every = max(1, round(p['diagnostics_period'] / p['step_period']))
        self._resend_ns = seconds_to_ns(p['lockstep_resend_timeout'])
        # Recorders are waited for with publish_clock: in lockstep at every step (the
        # window), in realtime at the first state only.
        self.tracks_recorders = bool(p['publish_clock'])
        self._recorders = RecorderProgress()
        self.recorder_holds = 0       # lockstep: times a step waited for a recorder
        self._window_ns = (p['recorder_window'] * self.period_ns
                           if self.lockstep and p['publish_clock'] else None)
        self._held = None             # lockstep: (needed progress ns, make events, since)
        self._first_step = None       # lockstep: the events that send the first step again
        self._first_sent_ns = None    # when the first step last went out again (a recorder)

    @property
    def recorders(self):
        """Return {recorder name: the stamp (ns) of the last step it wrote whole}."""
        return self._recorders.progress

    @property
    def recorders_left(self):
        """Return the recorders given up on (recorder_timeout), until their next report."""
        return self._recorders.left

    def stamp_ns(self, clock_now=None):
        """Stamp of the current step: ``k * step_period`` (the sim is the clock) or now."""
        return self.k * self.period_ns if self.sim_clock else clock_now

    # --- events ------------------------------------------------------------------------

    def _state(self, stamp, fresh=True):
        """
        Return the events that publish the current step's state.

        ``fresh``: a new step (not a lockstep resend): the sensors sample it and the
        environment is reported; a resend repeats the clock and the odometry only.
        """
        sim = self.sim
        if not np.all(np.isfinite(sim.x)):
            raise PlantDiverged(f'the plant state at t = {sim.t} s is not finite '
                                f'({sim.x.tolist()}): stopping, no state published')
        events = [('clock', stamp)] if self.params['publish_clock'] else []
        if fresh and self.k % self.params['disturbance_decimation'] == 0:
            events.append(('disturbance', stamp, sim.lumped_disturbance()))
            if self.actuators is not None:
                a = self.actuators
                events.append(('thrusters', stamp, list(a.thrust), list(a.angle),
                               tuple(sim.applied)))
            if sim.sea is not None:
                sea = sim.sea
                events.append(('environment', stamp, sea.tau_wind, sea.tau_waves,
                               sea.current_force(sim.x.tolist()), sea.current_world(),
                               sea.elevation(sim.t)))
        if fresh and self.sensors is not None:
            eta, nu = sim.eta, sim.nu
            sea, t = sim.sea, sim.t
            wave = (0.0, 0.0, 0.0) if sea is None else (lambda: sea.wave_motion(t, eta[2]))
            elevation = 0.0 if sea is None else (lambda: sea.elevation(t))
            wind = None if sea is None else (lambda: sea.apparent_wind(eta[2], nu[0], nu[1]))
            events.append(('ground_truth', stamp, eta, nu))
            for m in self.sensors.sample(sim.t, eta, nu, wave, elevation, wind):
                events.append(('measurement', stamp - seconds_to_ns(sim.t - m.t), m))
                self.published[SENSOR_TOPIC_KINDS[m.kind]] += 1
        if self.sensors is not None and self.lockstep:
            # After the step's measurements: a state estimator answers once it has them all.
            events.append(('sensor_step', stamp, dict(self.published)))
        if self.params['publish_odom']:
            events.append(('odom', stamp, sim.eta, sim.nu))
        if self.k % self._diag_every == 0:
            events.append(('diagnostics', stamp))
        return events

    def _finish(self, wall_now, waited_ns=0):
        """Return the ``done`` event; ``waited_ns``: realtime's wait for the last answer."""
        self.done = True
        self.wall_done_ns = wall_now - waited_ns
        message = f'simulated {self.params["duration"]} s: done'
        rtf = self.real_time_factor(wall_now)
        if rtf is not None:
            message += (f' (real-time factor {rtf:.3f}, {self.late_wrenches} late wrenches, '
                        f'{self.overruns} step overruns')
            if waited_ns:
                last = self.last_wrench_ns
                answered = last is not None and last >= (self.k - 1) * self.period_ns
                message += (f', {waited_ns * 1e-9:.3f} s for the last answer'
                            + ('' if answered else ': none came'))
            message += ')'
        elif (self.lockstep and self.wall_started_ns is not None
              and wall_now > self.wall_started_ns):
            steps_per_s = self.k / ((wall_now - self.wall_started_ns) * 1e-9)
            message += f' ({self.k} lockstep steps, {steps_per_s:.0f} steps per wall second'
            if self.recorder_holds:
                message += f', {self.recorder_holds} waits for a recorder'
            message += ')'
        return [('done', message)]

    def _settled(self, connected, wall_now):
        """Return True once ``connected`` has held for START_SETTLE s."""
        if not connected:
            self._connected_since = None
            return False
        if self._connected_since is None:
            self._connected_since = wall_now
        return wall_now - self._connected_since >= self.START_SETTLE * 1e9

    def _start(self, wall_now, clock_now):
        self.started = True
        self.wall_started_ns = self.sent_wall_ns = self._clock_sent_ns = wall_now
        mode = 'lockstep' if self.lockstep else 'realtime'
        events = self._state(self.stamp_ns(clock_now))
        if self._window_ns is not None:  # a resend of the first step, kept (copies)
            self._first_step = [tuple(v.copy() if isinstance(v, (np.ndarray, dict)) else v
                                      for v in e)
                                for e in self._state(self.stamp_ns(), fresh=False)
                                if e[0] != 'diagnostics']
        return [('log', safety.OK, f'{STARTED}: {mode}, step {self.params["step_period"]} s'),
                *events]

    # --- inputs ------------------------------------------------------------------------

    def on_wrench(self, stamp, tau, wall_now):
        """
        Take a decoded wrench (body FRD); in lockstep, the answer that advances a step.

        A wrench beyond ``wrench_limit`` in any DOF is dropped ('out_of_range').
        """
        limit = self.params['wrench_limit']
        for i, (v, lim) in enumerate(zip(tau, limit)):
            if abs(v) > lim:
                self.wrench.drop('out_of_range', f'tau[{i}] = {v:.6g}, beyond wrench_limit '
                                                 f'{lim:.6g}')
                return []
        return self._on_answer(stamp, wall_now, lambda: setattr(self, 'tau', tau))

    def on_thrusters(self, stamp, thrusts, angles, wall_now):
        """Take a decoded thruster command (N; rad, FRD), with ``input: thrusters``."""
        return self._on_answer(stamp, wall_now,
                               lambda: self.actuators.set_command(thrusts, angles))

    def _watchdog(self, stamp, events):
        """
        Realtime: return True if this step's last answer is older than ``wrench_timeout``.

        Entering and leaving the safe state (zero wrench, zero thrust) are logged; the next
        diagnostics report the timeout even if it is over by then.
        """
        timeout = seconds_to_ns(self.params['wrench_timeout'])
        if self._watch_start_ns is None:
            self._watch_start_ns = stamp  # before the first wrench: counted from the start
        last = self.last_wrench_ns if self.last_wrench_ns is not None else self._watch_start_ns
        if not timeout or stamp - last <= timeout:
            if self._lost_since_ns is not None:
                events.append(('log', safety.WARN, f'wrench back after '
                                                   f'{(stamp - self._lost_since_ns) * 1e-9:.3f} s '
                                                   'at zero: using it again'))
                self._lost_since_ns = None
            return False
        if self._lost_since_ns is None:
            self._lost_since_ns = stamp
            self.timeouts += 1
            message = (f'no wrench for {(stamp - last) * 1e-9:.3f} s (wrench_timeout '
                       f"{self.params['wrench_timeout']} s): zero wrench until one comes")
            self._timeout_report = message
            events.append(('log', safety.ERROR, message))
        return True

    def _idle_actuators(self):
        """Return the actuators commanded to zero thrust (angles held), or None."""
        a = self.actuators
        if a is not None:
            a.set_command([0.0] * len(a.thrusters), [angle for _, angle in a.command])
        return a

    def _on_answer(self, stamp, wall_now, take):
        if self.lockstep:
            if (not self.started or self.done or self._held is not None
                    or stamp != self.stamp_ns()):
                return []  # an answer to a step already taken (after a resend): ignore
            self.wrench.accept_stamp(stamp)
            take()
            return self._advance(wall_now)
        # On the simulator's clock no answer can be stamped after the current step (plus a
        # period of slack): a later one is bogus ('stamp_future').
        now = self.stamp_ns() if self.sim_clock and self.started else None
        latest = None if now is None else now + self.period_ns
        if self.wrench.accept_stamp(stamp, allow_equal=True, latest_ns=latest, now_ns=now):
            take()
            self.last_wrench_ns = stamp
        return []

    def _advance(self, wall_now):
        self.sim.t = self.k * self.params['step_period']
        self.sim.advance(self.tau, self.params['step_period'], self.actuators)
        self.k += 1
        stamp = self.stamp_ns()
        if self.end_ns is not None and stamp >= self.end_ns:
            # Every recorder has written the last step before the run is said to be over.
            return self._after_recorders(stamp - self.period_ns, self._finish, wall_now)
        # Within the window, and never before every recorder has the first step (stamp 0).
        return self._after_recorders(max(stamp - (self._window_ns or 0), 0),
                                     self._publish_state, wall_now)

    def _publish_state(self, wall_now):
        self.sent_wall_ns = wall_now
        return self._state(self.stamp_ns())

    # --- recorders (lockstep) ------------------------------------------------------------

    def _behind(self, need_ns):
        """Return the names of the recorders whose progress is before ``need_ns``."""
        if not self.tracks_recorders or not self.params['recorder_window']:
            return []
        return self._recorders.behind(need_ns)

    def _after_recorders(self, need_ns, make, wall_now):
        """Return ``make(wall_now)`` now if no recorder is behind ``need_ns``, else hold it."""
        if not self._behind(need_ns):
            return make(wall_now)
        self._held = (need_ns, make, wall_now)
        self.recorder_holds += 1
        return []

    def _release(self, wall_now):
        need_ns, make, _ = self._held
        if self._behind(need_ns):
            return []
        self._held = None
        return make(wall_now)

    def on_recorder_progress(self, name, stamp_ns, wall_now):
        """
        Take a recorder's progress: the stamp (ns) of the last step it has written whole.

        A recorder is waited for from its first report (a marine_dp recorder sends one,
        stamped -1 ns, when it starts).  Returns the events of a step it held, if this
        releases it.
        """
        if not self.tracks_recorders:
            return []
        self._recorders.report(name, stamp_ns)
        return self._release(wall_now) if self._held is not None else []

    def _first_step_again(self, wall_now):
        """
        Send the first step again if it is held for a recorder that has not written it.

        Every ``lockstep_resend_timeout`` wall seconds: the controller answers a repeated
        stamp with the same wrench, and a publisher that matched the recorder after its
        first message (the recorder cannot see the publisher's side) thus reaches it.
        """
        need_ns, _, since = self._held
        if self.k != 1 or need_ns > 0 or self._first_step is None:
            return []
        if wall_now - (self._first_sent_ns or since) <= self._resend_ns:
            return []
        self._first_sent_ns = wall_now
        late = ', '.join(self._behind(need_ns))
        return [('log', safety.WARN, f'recorder {late} has not written the first step within '
                                     'lockstep_resend_timeout: sending it again'),
                *self._first_step]

    def _recorder_timeout(self, wall_now):
        """Give up on the recorders that hold a step for over ``recorder_timeout`` s."""
        need_ns, _, since = self._held
        if wall_now - since <= seconds_to_ns(self.params['recorder_timeout']):
            return self._first_step_again(wall_now)
        message = self._leave_behind(self._behind(need_ns), need_ns)
        return [('log', safety.ERROR, message), *self._release(wall_now)]

    def _leave_behind(self, late, need_ns):
        """Stop waiting for the recorders ``late`` (recorder_timeout); return the ERROR text."""
        return self._recorders.leave_behind(late, need_ns, 'recorder_timeout',
                                            self.params['recorder_timeout'])

    def tick(self, wall_now, connected, clock_now=None):
        """
        Run the node's timer: the lockstep watchdog (start, resend) or one realtime step.

        ``connected``: the ROS graph's part of the start gate (subscribers and
        publishers matched), as the node sees it now.
        """
        if self.done:
            return []
        if self.lockstep:
            return self._lockstep_tick(wall_now, connected)
        return self._realtime_tick(wall_now, connected, clock_now)

    def _lockstep_tick(self, wall_now, connected):
        if not self.started:
            return self._start(wall_now, None) if self._settled(connected, wall_now) else []
        if self._held is not None:  # the answer was taken: nothing to resend
            return self._recorder_timeout(wall_now)
        if wall_now - self.sent_wall_ns <= self._resend_ns:
            return []
        self.sent_wall_ns = wall_now
        return [('log', safety.WARN, f'no wrench for step {self.k} within the resend '
                                     'timeout: sending the state again'),
                *self._state(self.stamp_ns(), fresh=False)]

    def _first_state_wait(self, wall_now):
        """
        Realtime, the first state: return ``(go, events)``, whether to step now and what to send.

        The first state waits for its answer (``first_answer_timeout``), as every step in
        lockstep, and then for every recorder heard from to have written it (its progress
        0), as lockstep's first step.  Meanwhile it is sent again every
        ``lockstep_resend_timeout``: a writer that matched a reader only after its first
        message (a reader sees its own side of a match alone) is heard then; the
        trajectory answers the repeated ``/clock`` again and the controller a repeated
        stamp with the same wrench.  A recorder that has not written it within
        ``recorder_timeout`` is left behind with an ERROR.
        """
        waited_ns = wall_now - self.wall_started_ns
        if self.last_wrench_ns != 0:
            if waited_ns < seconds_to_ns(self.params['first_answer_timeout']):
                # /clock(0) goes out again for a node matched after the first one (the
                # trajectory answers it again), and the whole first state every
                # lockstep_resend_timeout, for a writer that matched its reader after the
                # first message (the controller answers a repeat with the same wrench).
                if wall_now - (self._first_sent_ns or self.wall_started_ns) > self._resend_ns:
                    return False, self._first_state_again(
                        wall_now, 'no wrench for the first state within '
                                  'lockstep_resend_timeout: sending it again')
                if (self.params['publish_clock']
                        and wall_now - self._clock_sent_ns > self.CLOCK_REPEAT * 1e9):
                    self._clock_sent_ns = wall_now
                    return False, [('clock', 0)]
                return False, []
            # No answer: nothing a recorder waits for can come, so no wait for them either.
            return True, [('log', safety.WARN, f'no wrench for the first state within '
                                               f'{waited_ns * 1e-9:.1f} s: starting with zero '
                                               'wrench')]
        late = self._behind(0)
        if not late:
            return True, []
        if waited_ns > seconds_to_ns(self.params['recorder_timeout']):
            return True, [('log', safety.ERROR, self._leave_behind(late, 0))]
        if wall_now - (self._first_sent_ns or self.wall_started_ns) <= self._resend_ns:
            return False, []
        return False, self._first_state_again(
            wall_now, f'recorder {", ".join(late)} has not written the first state within '
                      'lockstep_resend_timeout: sending it again')

    def _first_state_again(self, wall_now, why):
        """Realtime: return a WARN ``why`` and the first state's clock and odometry again."""
        self._first_sent_ns = self._clock_sent_ns = wall_now
        return [('log', safety.WARN, why),
                *(e for e in self._state(0, fresh=False) if e[0] != 'diagnostics')]

    def _realtime_tick(self, wall_now, connected, clock_now):
        if self._end_wall_ns is not None:
            return self._last_answer_wait(wall_now)
        events = []
        if self.started and self.k > 0 and wall_now - self._last_tick_ns > 1.5 * self.period_ns:
            self.overruns += 1
        self._last_tick_ns = wall_now
        if self.sim_clock:
            if not self.started:
                if not self._settled(connected, wall_now):
                    return []
                return self._start(wall_now, clock_now)  # the initial state, stamped 0
            if self.k == 0:
                go, events = self._first_state_wait(wall_now)
                if not go:
                    return events
                self.wall_started_ns = wall_now
            zero = self._watchdog(self.stamp_ns(), events)
            if self.last_wrench_ns != self.stamp_ns():
                self.late_wrenches += 1
                if len(self.held) < HELD_KEPT:
                    self.held.append((self.stamp_ns(), None if zero else self.last_wrench_ns))
            self.sim.t = self.k * self.params['step_period']
        elif self.wall_started_ns is None:
            self.started = True
            self.wall_started_ns = wall_now
            zero = False
        else:
            zero = self._watchdog(self.stamp_ns(clock_now), events)
        if zero:
            self.timed_out += 1
            self.sim.advance(np.zeros(3), self.params['step_period'], self._idle_actuators())
        else:
            self.sim.advance(self.tau, self.params['step_period'], self.actuators)
        self.k += 1
        if self.end_ns is not None and self.k * self.period_ns >= self.end_ns:
            self._end_wall_ns = wall_now
            return events + self._last_answer_wait(wall_now)
        return events + self._state(self.stamp_ns(clock_now))

    def _last_answer_wait(self, wall_now):
        """
        Realtime, the duration reached: return ``done`` once the last state has its answer.

        On the simulator's clock the run ends when the wrench stamped with the last state
        has come (every earlier one has then come too: a reliable stream is in order), or
        LAST_ANSWER_TIMEOUT wall s after the duration was reached, or at once while the
        watchdog holds zero wrench: the controller is told the run is done only once it
        has answered every state, so a recorder gets those answers too.  The plant does not
        move meanwhile; the real-time factor counts up to the duration.
        """
        last = (self.k - 1) * self.period_ns
        waited_ns = wall_now - self._end_wall_ns
        if (self.sim_clock and self._lost_since_ns is None
                and (self.last_wrench_ns is None or self.last_wrench_ns < last)
                and waited_ns < self.LAST_ANSWER_TIMEOUT * 1e9):
            return []
        return self._finish(wall_now, waited_ns)

    # --- status ------------------------------------------------------------------------

    def real_time_factor(self, wall_now):
        """Return simulated over wall seconds since the start (realtime), or None."""
        if self.lockstep or self.wall_started_ns is None:
            return None
        wall = ((self.wall_done_ns or wall_now) - self.wall_started_ns) * 1e-9
        return self.sim.t / wall if wall > 0 else None

    def diagnostics(self, wall_now):
        """Return ``(level, message, [(key, value)])`` of the simulator now."""
        level, message = safety.OK, 'simulating'
        values = self.wrench.status_values() + [('sim time (s)', f'{self.sim.t:.6f}'),
                                                ('steps', str(self.k))]
        waves = self.sim.sea.waves if self.sim.sea is not None else None
        if waves is not None:  # what the report needs to draw JONSWAP beside the record
            values += [('waves.hs', repr(waves.hs)), ('waves.tp', repr(waves.tp)),
                       ('waves.gamma', repr(waves.gamma))]
        rtf = self.real_time_factor(wall_now)
        if rtf is not None:
            values += [('real-time factor', f'{rtf:.3f}'),
                       ('late wrenches', str(self.late_wrenches)),
                       (HELD_KEY, format_stamp_pairs(self.held)),
                       ('step overruns', str(self.overruns))]
            self.held = []  # named: the next report names the ones after these
            if rtf < MIN_REAL_TIME_FACTOR and self.sim.t >= 1.0:
                level, message = safety.WARN, (
                    f'falling behind real time: real-time factor {rtf:.3f} '
                    f'(below {MIN_REAL_TIME_FACTOR})')
        if self.wrench.total_dropped():
            level, message = safety.WARN, 'dropped wrench messages'
        if self.tracks_recorders:
            values.append(('recorders', ', '.join(f'{n}@{ns}'
                                                  for n, ns in self.recorders.items())))
            if self.lockstep:
                values.append(('recorder waits', str(self.recorder_holds)))
            if self.recorders_left:
                level, message = safety.WARN, (f'went on without recorder '
                                               f'{", ".join(self.recorders_left)} '
                                               '(recorder_timeout): its bag may miss messages')
        if not self.lockstep:
            values += [('wrench timeouts', str(self.timeouts)),
                       ('steps at zero wrench (wrench_timeout)', str(self.timed_out))]
        if self._lost_since_ns is not None or self._timeout_report is not None:
            level = safety.ERROR
            message = self._timeout_report + ('' if self._lost_since_ns is not None
                                              else ' (since the last report; recovered)')
            self._timeout_report = None if self._lost_since_ns is None else message
        return level, message, values
