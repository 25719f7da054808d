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
A load change found in the GNSS innovations: the filter's LF covariance widened (a quick bias).

The DP filter's bias ``b`` moves slowly, on purpose: a fast bias lets the wave motion
through to the thrusters (docs/estimation.md). So when the load itself steps, as when the
current turns, the bias lags it for minutes, and so do the velocity and position estimates
every controller acts on. A consistent filter's innovations are white, of covariance
``S``; after a step of the load they keep one sign.

:class:`BiasReset` keeps the exponential mean ``m`` of the accepted GNSS innovations
``nu_k`` (m, NED), of time constant ``T`` (``window``, s)::

    a_k = 1 - exp(-dt_k / T),    m_k = m_{k-1} + a_k (nu_k - m_{k-1}),

and, alike, the mean ``S_bar`` of their covariances.  For white innovations of covariance
``S`` at a constant ``a``, ``m`` has covariance ``a / (2 - a) S``, so

    q = m^T (a / (2 - a) S_bar)^-1 m

is about chi-square with 2 dof.  A sea whose innovations are not white (the rough sea's:
the wave model's error) moves ``m`` more than that, so with ``spread_window`` ``T_s`` > 0
the bound is put on

    q = m^T (a / (2 - a) S_bar + C)^-1 m,    C_k = C_{k-1} + b_k (m_k m_k^T - C_{k-1}),

with ``b_k = 1 - exp(-dt_k / T_s)`` and ``C`` normalised by the sum of its weights: the mean
of ``m m^T`` over the fixes whose ``q`` was below ``spread_gate``, so that the step itself
does not enter it.  For white innovations ``C`` tends to about ``a / (2 - a) S``, which
halves ``q``.  Once ``q`` exceeds ``threshold`` (and at least one
window has passed since the start or the last detection), the caller adds ``added`` to
the low-frequency block of the covariance: ``sigma^2`` to the bias's variances, and
``position_sigma^2`` and ``velocity_sigma^2`` to those of the horizontal position and
velocity, which lag the load as the bias does.  The next fixes then move all three
towards the new load at the gains that covariance gives; ``m`` starts again from zero.
Nothing else of the filter changes.  Widening the bias alone makes it overshoot (the
filter explains the position it missed by a force alone, through a double integrator:
nearly three times the load on one run).  Innovations that stay white seldom cross the
bound (none in the moderate sea's station keeping, in ``test_observer`` and on the
suite's seeds); the rough sea's are not white, and there the plain statistic fires in 8
runs of 10 and the spread's in 4 (docs/estimation.md, A load that steps).
"""

import math

import numpy as np

from marine_dp.core.errors import ConfigError


class BiasReset:
    """
    The detector of a load change; see the module docstring.

    Parameters
    ----------
    window : float
        ``T`` (s), > 0: the time constant of the innovations' mean, and the shortest time
        between two detections.
    threshold : float
        The bound on ``q`` (chi-square, 2 dof), > 0.
    sigma : array_like, shape (3,)
        Standard deviations added to the bias at a detection (N, N, N m; NED), > 0.
    position_sigma, velocity_sigma : float
        Standard deviations added to the horizontal position (m, NED) and velocity (m/s,
        body) at a detection, >= 0.
    spread_window : float
        ``T_s`` (s), >= 0: the time constant of the mean's own spread ``C``; 0 leaves it out.
    spread_gate : float
        The fixes whose ``q`` is below it, > 0, enter ``C``.

    Raises
    ------
    ConfigError
        Naming ``bias.reset.*`` and the problem.

    """

    def __init__(self, window, threshold, sigma, position_sigma=0.0, velocity_sigma=0.0,
                 spread_window=0.0, spread_gate=5.0):
        if not window > 0.0:
            raise ConfigError('bias.reset.window', f'must be > 0 s, got {window}')
        if not threshold > 0.0:
            raise ConfigError('bias.reset.threshold', f'must be > 0, got {threshold}')
        sigma = np.asarray(sigma, float)
        if sigma.shape != (3,) or not np.all(sigma > 0.0):
            raise ConfigError('bias.reset.sigma', f'must be 3 values > 0, got {sigma}')
        for name, value in (('position_sigma', position_sigma),
                            ('velocity_sigma', velocity_sigma)):
            if not value >= 0.0:
                raise ConfigError(f'bias.reset.{name}', f'must be >= 0, got {value}')
        if not (spread_window >= 0.0 and math.isfinite(spread_window)):
            raise ConfigError('bias.reset.spread_window',
                              f'must be a finite number >= 0 s, got {spread_window}')
        if not spread_gate > 0.0:
            raise ConfigError('bias.reset.spread_gate', f'must be > 0, got {spread_gate}')
        self.window, self.threshold = float(window), float(threshold)
        self.spread_window, self.spread_gate = float(spread_window), float(spread_gate)
        p, v = float(position_sigma) ** 2, float(velocity_sigma) ** 2
        #: What a detection adds to the variances of ``[eta, nu, b]`` (the filter's first
        #: nine states), shape (9,).
        self.added = np.concatenate([[p, p, 0.0, v, v, 0.0], sigma * sigma])
        self.detections = 0
        self.restart()

    def restart(self):
        """Forget the innovations (the filter started again); keep the count."""
        self.mean = np.zeros(2)
        self.covariance = None
        self.since = 0.0  # s since the start or the last detection
        self.statistic = 0.0  # the last q
        self.spread = np.zeros((2, 2))  # C times the sum of its weights
        self.spread_weight = 0.0

    def take(self, innovation, covariance, dt):
        """
        Take one accepted GNSS innovation; return True when a load change is detected.

        Parameters
        ----------
        innovation : array_like, shape (2,)
            ``nu_k`` (m, NED): the fix less the filter's predicted measurement.
        covariance : array_like, shape (2, 2)
            ``S_k`` (m^2): the innovation's covariance.
        dt : float
            Seconds since the previous fix the filter took, > 0.

        """
        a = 1.0 - math.exp(-dt / self.window)
        S = np.asarray(covariance, float)
        self.mean = self.mean + a * (np.asarray(innovation, float) - self.mean)
        self.covariance = S if self.covariance is None else self.covariance + a * (
            S - self.covariance)
        self.since += dt
        m = self.mean
        bound = self.covariance * (a / (2.0 - a))
        if self.spread_window > 0.0:
            if self.spread_weight > 0.0:
                bound = bound + self.spread / self.spread_weight
            self.statistic = float(m @ np.linalg.solve(bound, m))
            if self.statistic < self.spread_gate:
                b = 1.0 - math.exp(-dt / self.spread_window)
                self.spread = self.spread + b * (np.outer(m, m) - self.spread)
                self.spread_weight += b * (1.0 - self.spread_weight)
        if self.since < self.window:
            return False
        if self.spread_window <= 0.0:
            self.statistic = float(m @ np.linalg.solve(bound, m))
        if not self.statistic > self.threshold:
            return False
        self.detections += 1
        self.mean = np.zeros(2)
        self.since = 0.0
        return True
