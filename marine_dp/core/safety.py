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
The safety supervisor around the sampled controller, and its health monitor.

ROS-free: ``dp_controller`` and the offline :class:`~marine_dp.core.simulation.SampledLoop`
step the same :class:`Supervisor`, so a lockstep run stays equal to the offline loop.

Each sample, in this order (the safe states, from the ``safety.*`` parameters):

1. **Non-finite** tau or estimates: publish zero, reset the estimates to ``theta0``,
   ERROR.
2. **Implausible estimates**: an entry of theta_hat beyond ``safety.max_parameter_estimate``
   or of the Fourier weights beyond ``safety.max_fourier_weight``: reset to ``theta0``,
   zero weights, ERROR naming the entry (finite but absurd is caught like NaN).
3. **Tracking error** beyond ``safety.max_tracking_error`` (per DOF: m, m, rad):
   adaptation frozen (the estimates are held, the feedback keeps acting), ERROR; it
   resumes once every error is back below half its limit.
4. **Saturation**: every DOF of tau clipped to ``+-safety.max_wrench``; while the last
   command was clipped the estimates are held (conditional integration, no windup).

The :class:`HealthMonitor` looks at windows of ``safety.health_window`` seconds of
controller time and raises WARN while the loop is unhealthy, before it diverges:
the largest error of a window more than twice that of the window before (and above
1 % of its limit), tau saturated in more than 5 % of the window's samples, or an
estimate past half its plausibility limit.
"""

import math

import numpy as np

from marine_dp.core.controller import control_from
from marine_dp.core.errors import NonFiniteInput

OK, WARN, ERROR = 0, 1, 2
DOF_NAMES = ('x', 'y', 'psi')


class SafetyLimits:
    """
    The supervisor's limits (``dp_controller``'s ``safety.*``).

    Parameters
    ----------
    max_wrench : array_like, shape (3,)
        |tau| per DOF (N, N, N m), > 0.
    max_tracking_error : array_like, shape (3,)
        |z1| per DOF (m, m, rad), > 0.
    max_parameter_estimate : float
        Bound on every |theta_hat_i| (units of M and D), > 0.
    max_fourier_weight : float
        Bound on every |W_ij| (N), > 0.
    health_window : float
        Length of the health monitor's windows (s of controller time), > 0.
    anti_windup_threshold : float
        Share of |tau| the thrusters may fall short by before the estimates are held
        (see :meth:`Supervisor.report_actuation`); 0 turns that off.

    """

    def __init__(self, max_wrench, max_tracking_error, max_parameter_estimate,
                 max_fourier_weight, health_window, anti_windup_threshold=0.0):
        self.max_wrench = np.array(max_wrench, dtype=float)
        self.max_tracking_error = np.array(max_tracking_error, dtype=float)
        self.max_parameter_estimate = float(max_parameter_estimate)
        self.max_fourier_weight = float(max_fourier_weight)
        self.health_window = float(health_window)
        self.anti_windup_threshold = float(anti_windup_threshold)
        # Plain floats for the per-sample checks (numpy's call overhead on 3-vectors is most
        # of a step otherwise).
        self.wrench_rows = tuple(float(v) for v in self.max_wrench)
        self.error_rows = tuple(float(v) for v in self.max_tracking_error)


def _beyond(x, limit):
    """Return True if some |x_ij| exceeds ``limit`` (one dot product when none can)."""
    v = x.ravel()
    if float(v @ v) <= limit * limit:  # max |x_ij| <= the Frobenius norm
        return False
    return float(np.abs(v).max()) > limit


class HealthMonitor:
    """
    Windows of controller time: growing error, saturation, drifting estimates (WARN).

    Parameters
    ----------
    limits : SafetyLimits

    """

    GROWTH = 2.0          # a window's largest error against the previous window's
    FLOOR = 0.01          # errors below this share of their limit never count as growing
    SATURATED_SHARE = 0.05
    ESTIMATE_SHARE = 0.5  # of the plausibility limit

    def __init__(self, limits):
        self.limits = limits
        self.reset()

    def reset(self):
        """Forget every window."""
        self.elapsed = 0.0
        self.samples = 0
        self.saturated = 0
        self.window_max = [0.0, 0.0, 0.0]
        self.previous_max = None
        self.warning = None

    def update(self, dt, z1, saturated, theta_hat, W):
        """
        Account one sample; at the end of a window, set :attr:`warning` (or None).

        ``z1`` is three floats (m, m, rad); ``theta_hat`` and ``W`` the estimates.
        """
        lim, wm = self.limits, self.window_max
        for i in range(3):
            v = abs(z1[i]) / lim.error_rows[i]
            if v > wm[i]:
                wm[i] = v
        self.samples += 1
        self.saturated += bool(saturated)
        self.elapsed += dt
        if self.elapsed < lim.health_window - 0.5 * dt:  # whole samples, not float sums
            return
        reasons = []
        if self.previous_max is not None:
            for i in range(3):
                if not (wm[i] > self.GROWTH * self.previous_max[i] and wm[i] > self.FLOOR):
                    continue
                reasons.append(
                    f'tracking error growing: max |z1_{DOF_NAMES[i]}| '
                    f'{self.previous_max[i] * lim.max_tracking_error[i]:.3g} -> '
                    f'{self.window_max[i] * lim.max_tracking_error[i]:.3g} over '
                    f'{lim.health_window:g} s')
        share = self.saturated / self.samples
        if share > self.SATURATED_SHARE:
            reasons.append(f'wrench saturated in {100 * share:.0f} % of the last '
                           f'{lim.health_window:g} s')
        th = float(np.abs(theta_hat).max()) / lim.max_parameter_estimate
        w = float(np.abs(W).max()) / lim.max_fourier_weight if W.size else 0.0
        if th > self.ESTIMATE_SHARE:
            reasons.append(f'parameter estimates drifting: max |theta_hat| at {100 * th:.0f} % '
                           'of safety.max_parameter_estimate')
        if w > self.ESTIMATE_SHARE:
            reasons.append(f'Fourier weights drifting: max |W| at {100 * w:.0f} % of '
                           'safety.max_fourier_weight')
        self.warning = '; '.join(reasons) or None
        self.previous_max = wm
        self.window_max = [0.0, 0.0, 0.0]
        self.elapsed, self.samples, self.saturated = 0.0, 0, 0


class Supervisor:
    """
    Step an AdaptiveController under the safety limits; see the module docstring.

    Parameters
    ----------
    controller : AdaptiveController
    limits : SafetyLimits

    Attributes
    ----------
    level : int
        OK, WARN or ERROR of the last sample.
    message : str
        The reason of that level ('tracking' when OK).
    counts : dict
        How often each safe state was entered: ``non_finite``, ``implausible``,
        ``frozen`` (samples with adaptation frozen by the error limit), ``saturated``.

    """

    def __init__(self, controller, limits):
        self.controller = controller
        self.limits = limits
        self.health = HealthMonitor(limits)
        self.frozen = False
        self.saturated = False
        self.actuator_limited = False  # the last command was beyond the thrusters
        self.counts = {'non_finite': 0, 'implausible': 0, 'frozen': 0, 'saturated': 0,
                       'actuator_limited': 0}
        self.level, self.message = OK, 'tracking'

    def step(self, dt, eta, nu, reference, feedforward=None):
        """
        Return tau (body frame, N, N, N m) for this sample, always finite and within limits.

        ``feedforward`` (N, N, N m, body FRD, finite), if given, is the estimated
        environment wrench on the hull: taken off the law's command before the limits.

        Sets :attr:`level` and :attr:`message`.
        """
        c, lim = self.controller, self.limits
        try:
            hold = self.frozen or self.saturated or self.actuator_limited
            tau = c.step(dt, eta, nu, reference, adapt=not hold)
        except NonFiniteInput:
            self.counts['non_finite'] += 1  # refused before it reaches the estimates
            self.level, self.message = ERROR, 'non-finite input refused: zero wrench'
            return np.zeros(3)
        t = tau.tolist()
        # A non-finite estimate reaches tau (Y_d theta_hat, W^T phi; NaN * 0 is NaN).
        if not (math.isfinite(t[0]) and math.isfinite(t[1]) and math.isfinite(t[2])):
            self.counts['non_finite'] += 1
            c.reset()
            self.health.reset()
            self.saturated = False
            self.level, self.message = ERROR, ('non-finite command suppressed; estimates '
                                               'reset to theta0')
            return np.zeros(3)
        level, reasons = OK, []
        law = c.last
        bad = self.implausible()
        if bad:
            self.counts['implausible'] += 1
            c.reset()
            c.last = law
            t = control_from(law, c.theta_hat, c.W).tolist()
            self.health.reset()
            level = ERROR
            reasons.append(f'{bad}: estimates reset to theta0')
        z1 = law.z1.tolist()
        er = lim.error_rows
        over = [i for i in range(3) if abs(z1[i]) > er[i]]
        if over:
            i = over[0]
            self.frozen = True
            level = ERROR
            reasons.append(f'tracking error |z1_{DOF_NAMES[i]}| = {abs(z1[i]):.3g} beyond '
                           f'safety.max_tracking_error {er[i]:g}: adaptation frozen')
        elif self.frozen and all(abs(z1[i]) < 0.5 * er[i] for i in range(3)):
            self.frozen = False
        elif self.frozen:
            level = max(level, WARN)
            reasons.append('adaptation frozen until the tracking error is below half its '
                           'limit')
        self.counts['frozen'] += self.frozen
        if feedforward is not None:  # off the law's command, whichever made it, then limited
            t = [t[i] - float(feedforward[i]) for i in range(3)]
        wr = lim.wrench_rows
        self.saturated = False
        for i in range(3):
            if t[i] > wr[i]:
                t[i], self.saturated = wr[i], True
            elif t[i] < -wr[i]:
                t[i], self.saturated = -wr[i], True
        self.counts['saturated'] += self.saturated
        self.health.update(dt, z1, self.saturated, c.theta_hat, c.W)
        if self.health.warning:
            level = max(level, WARN)
            reasons.append(self.health.warning)
        self.level = level
        self.message = '; '.join(reasons) if reasons else 'tracking'
        return np.array(t)

    def implausible(self):
        """Name the first estimate beyond its plausibility limit, or return ''."""
        c, lim = self.controller, self.limits
        th = c.theta_hat
        if _beyond(th, lim.max_parameter_estimate):
            i = int(np.abs(th).argmax())
            return (f'theta_hat[{c.theta_names[i]}] = {c.theta_hat[i]:.3g} beyond '
                    f'safety.max_parameter_estimate {lim.max_parameter_estimate:g}')
        if c.W.size and _beyond(c.W, lim.max_fourier_weight):
            return (f'Fourier weight max |W| = {np.abs(c.W).max():.3g} beyond '
                    f'safety.max_fourier_weight {lim.max_fourier_weight:g}')
        return ''

    def reset(self):
        """Reset the estimates and every latch (as at start)."""
        self.controller.reset()
        self.health.reset()
        self.frozen = self.saturated = False
        self.level, self.message = OK, 'tracking'

    def report_actuation(self, commanded, achieved):
        """
        Tell the supervisor what the thrusters could give of the last command (anti-windup).

        With ``anti_windup_threshold`` > 0, a command whose allocation residual
        ``|tau - achieved|`` exceeds that share of ``|tau|`` holds the estimates on the
        next sample, as a clipped command does: the law must not learn from a wrench the
        vessel did not get.
        """
        limit = self.limits.anti_windup_threshold
        if limit <= 0.0:
            self.actuator_limited = False
            return
        r = [a - b for a, b in zip(commanded, achieved)]
        size = math.sqrt(sum(v * v for v in commanded))
        self.actuator_limited = math.sqrt(sum(v * v for v in r)) > limit * max(size, 1e-9)
        if self.actuator_limited:
            self.counts['actuator_limited'] += 1

    def status_values(self):
        """Return ``[(key, value)]`` of the counters, for diagnostics."""
        return [('safety: ' + k.replace('_', ' '), str(v)) for k, v in self.counts.items()] + [
            ('adaptation frozen', str(self.frozen).lower())]
