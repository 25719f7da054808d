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
The ``state_estimator`` protocol: measurements and the commanded wrench in, odometry out.

Each step predicts the :class:`~marine_dp.core.observer.Observer` over one
``control_period`` with the last commanded wrench, then applies the measurements that came
since the last step in a fixed order (GNSS, then heading and yaw rate, then velocity, then
the wave elevation of the drift model, then the apparent wind of the wind model; each
in arrival order), and answers with the estimate (and, with a ``feedforward.*`` term on,
the feedforward wrench of the same stamp):

* lockstep: a step is the simulator's ``sensors/step`` of stamp t, which says how many
  messages it has published on each sensor topic so far; the step runs once that many have
  come on each (dropped ones count: they came), and the wrench of the step before, so a
  repeat gives the same estimate whatever the order of delivery.  A repeated step (the
  simulator's resend) gets the same odometry again.
* realtime: a step on the node's timer, stamped with the node clock (and, until the
  first estimate, on each measurement, so that the first fix and heading answer at once).

It starts at the first GNSS fix and heading.  A measurement with a non-finite value, a
covariance that is not positive definite, a stamp going backwards or (realtime) more than
``future_tolerance`` after the node clock is dropped and counted; one the filter rejects
(innovation beyond ``innovation.gate``) is counted, and ``innovation.reset_after`` of those
in a row restart the filter at once at the latest fix and heading, with an ERROR.
Without a GNSS fix for ``dead_reckoning.warn_after`` (``error_after``) seconds the status
is WARN (ERROR): dead reckoning.
"""

import numpy as np

from marine_dp.core import safety
from marine_dp.core.assembly import estimator_from_params
from marine_dp.core.observer import ORDER
from marine_dp.runtime.inputs import (GNSS_TOPIC, IMU_TOPIC, InputCounter, seconds_to_ns,
                                      SENSOR_STEP_TOPIC, VELOCITY_TOPIC, WAVE_TOPIC,
                                      WIND_TOPIC, WRENCH_TOPIC)


class EstimatorRuntime:
    """
    The estimator's protocol around an Observer.

    Every ``on_*`` method returns a list of events: ``('odom', stamp_ns, eta, nu,
    pose_covariance, velocity_covariance)`` (NED / FRD, covariances (3, 3)), after it with
    a ``feedforward.*`` term ``('feedforward', stamp_ns, tau_ff)`` (body FRD),
    ``('diagnostics', stamp_ns)`` and ``('log', level, message)``.
    """

    def __init__(self, params, warn=None, error=None):
        self.params = params
        self.estimator = estimator_from_params(params)
        self.lockstep = params['time_mode'] == 'lockstep'
        self.inputs = {'gnss': InputCounter(GNSS_TOPIC, warn, error),
                       'imu': InputCounter(IMU_TOPIC, warn, error),
                       'velocity': InputCounter(VELOCITY_TOPIC, warn, error),
                       'wave': InputCounter(WAVE_TOPIC, warn, error),
                       'wind': InputCounter(WIND_TOPIC, warn, error)}
        self.wrench = InputCounter(WRENCH_TOPIC, warn, error)
        self.step_input = InputCounter(SENSOR_STEP_TOPIC, warn)
        self.came = {k: 0 for k in ORDER}     # messages that came, dropped or not
        self.pending = {k: [] for k in ORDER}  # accepted, not yet applied
        self.tau, self.tau_ns = np.zeros(3), None
        self.steps = 0
        self.tick = None            # lockstep: (stamp_ns, counts) waiting to be answered
        self.last_answer = None     # lockstep: (stamp_ns, events) for resends
        self._worst = None
        self._future_ns = seconds_to_ns(params['future_tolerance'])
        self._diag_ns = seconds_to_ns(params['diagnostics_period'])
        self._next_diag_ns = 0

    @property
    def observer(self):
        """Return the Observer."""
        return self.estimator.observer

    # --- inputs ------------------------------------------------------------------------

    def _take(self, kind, stamp, now, value):
        """Count one decoded measurement of ``kind``; keep it if its stamp is good."""
        counter = self.inputs[kind]
        clock = None if self.lockstep else now
        latest = None if clock is None else clock + self._future_ns
        if counter.accept_stamp(stamp, allow_equal=True, latest_ns=latest, now_ns=clock):
            self.pending[kind].append((stamp, value))

    def dropped(self, kind):
        """Count a message the decoder dropped: it came all the same (lockstep counts it)."""
        self.came[kind] += 1
        return self._lockstep_ready()

    def on_gnss(self, stamp, xy, variance, now=None):
        """Take a GNSS fix ``[x, y]`` (NED, m) with its variances (m^2)."""
        self.came['gnss'] += 1
        self._take('gnss', stamp, now, (tuple(xy), tuple(variance)))
        return self._ready(now)

    def on_imu(self, stamp, heading, variance, rate=None, rate_variance=None, now=None):
        """Take a heading (rad, NED) and, if given, a yaw rate (rad/s, FRD)."""
        self.came['imu'] += 1
        self._take('imu', stamp, now, (heading, variance, rate, rate_variance))
        return self._ready(now)

    def on_velocity(self, stamp, uv, variance, now=None):
        """Take a body velocity ``[u, v]`` (m/s, FRD) with its variances."""
        self.came['velocity'] += 1
        self._take('velocity', stamp, now, (tuple(uv), tuple(variance)))
        return self._lockstep_ready()

    def on_wave(self, stamp, zeta, now=None):
        """Take a wave elevation ``zeta`` (m, up) for the drift model (wave_drift.enabled)."""
        self.came['wave'] += 1
        self._take('wave', stamp, now, float(zeta))
        return self._lockstep_ready()

    def on_wind(self, stamp, apparent, now=None):
        """Take an apparent wind ``(x, y)`` (m/s, body FRD) for the wind model."""
        self.came['wind'] += 1
        self._take('wind', stamp, now, (float(apparent[0]), float(apparent[1])))
        return self._lockstep_ready()

    def on_wrench(self, stamp, tau, now=None):
        """Take the commanded wrench (body FRD): the input of the next prediction."""
        clock = None if self.lockstep else now
        if self.wrench.accept_stamp(stamp, allow_equal=True, now_ns=clock):
            self.tau, self.tau_ns = np.array(tau, float), stamp
        return self._lockstep_ready()

    def on_step(self, stamp, counts):
        """Lockstep: the simulator's step ``stamp`` with its published ``counts`` per kind."""
        if self.last_answer is not None and stamp == self.last_answer[0]:
            return list(self.last_answer[1])  # the simulator resent this step
        if self.tick is not None and stamp == self.tick[0]:
            return self._lockstep_ready()  # resent while its measurements are on their way
        if not self.step_input.accept_stamp(stamp):
            return []
        self.tick = (stamp, dict(counts))
        return self._lockstep_ready()

    def on_timer(self, now):
        """Realtime: one step stamped ``now``."""
        if self.lockstep:
            return []
        return self._step(now)

    # --- steps ---------------------------------------------------------------------------

    def _ready(self, now):
        """
        Return the events a measurement makes possible.

        Lockstep: the step it completes.  Realtime: before the first estimate, a step at
        once (the first fix and heading start the filter without waiting for the timer:
        on the simulator's clock the timer would wait for a clock that waits for this).
        """
        if self.lockstep:
            return self._lockstep_ready()
        if self.estimator.last_ns is None and now is not None:
            return self._step(now)
        return []

    def _lockstep_ready(self):
        if not self.lockstep or self.tick is None:
            return []
        stamp, counts = self.tick
        if any(self.came[k] < counts.get(k, 0) for k in ORDER):
            return []  # a measurement of this step is still on its way
        last = self.estimator.last_ns
        if last is not None and self.tau_ns != last:
            return []  # the wrench of the step before is still on its way
        self.tick = None
        events = self._step(stamp)
        answer = [e for e in events if e[0] in ('odom', 'feedforward')]
        if answer:
            self.last_answer = (stamp, answer)
        return events

    def _step(self, stamp):
        est = self.estimator
        estimate, logs = est.step(stamp, self.tau, self.pending)
        for k in ORDER:
            self.pending[k] = []
        self.steps += 1
        events = [('log', level, message) for level, message in logs]
        if est.status[0] > safety.OK and (self._worst is None or est.status[0] > self._worst[0]):
            self._worst = est.status
        if estimate is not None:
            events.append(('odom', stamp, *estimate))
            ff = est.feedforward(stamp)
            if ff is not None:
                events.append(('feedforward', stamp, ff))
        return events + self._diagnostics_due(stamp)

    def _diagnostics_due(self, stamp):
        if stamp >= self._next_diag_ns:
            self._next_diag_ns = stamp + self._diag_ns
            return [('diagnostics', stamp)]
        return []

    def diagnostics(self):
        """Return ``(level, message, [(key, value)])``: the worst status since the last call."""
        est = self.estimator
        level, message = est.status
        if self._worst is not None and self._worst[0] > level:
            level, message = self._worst[0], f'{self._worst[1]} (since the last report)'
        self._worst = None
        drops = sum(c.total_dropped() for c in self.inputs.values())
        if level == safety.OK and drops:
            level, message = safety.WARN, 'dropped bad measurements'
        values = []
        for c in (*self.inputs.values(), self.wrench):
            values += c.status_values()
        values += [('steps', str(self.steps)), ('time mode', self.params['time_mode'])]
        return level, message, values + est.status_values()
