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
The safety supervisor of N runs at once: its safe states as masks, run by run.

:class:`BatchSupervisor` is :class:`~marine_dp.core.safety.Supervisor`'s step for a batch
of the paper's law (an :class:`~marine_dp.core.controller.AdaptiveController` stepping
(N, 3) arrays), of the PID (:class:`~marine_dp.core.baselines.NonlinearPID`) or of the
reconstruction of Du et al. (2018) (:class:`~marine_dp.core.du2018.Du2018`), in the same
order (see :mod:`marine_dp.core.safety`): a run whose command is not finite gets zero
and its estimates back at theta0; a run whose estimates are beyond their plausibility
limits is reset and commanded from theta0; a run whose tracking error is beyond its limit
has its adaptation frozen until every error is below half the limit; every run's command
is clipped to ``safety.max_wrench``, and a clipped command, or one the thrusters fell
short of (:meth:`report_actuation`), holds that run's estimates on the next sample.  Each
decision is a boolean array (N,), so runs go in and out of their safe states on their
own; the estimates of the runs that hold are kept by the controller's ``adapt`` mask.
The health monitor's warnings (a status, not an action) are not kept.
"""

import math

import numpy as np

from marine_dp.core.controller import AdaptiveController, control_from, rows_with_rates
from marine_dp.core.du2018 import Du2018


def tile_state(controller, runs, theta0=None):
    """
    Give a fresh ``controller`` one copy of its state per run; return the single start.

    Its estimates and what it adapts (``theta_hat``, ``W`` and ``state_names``: the
    paper's law's, the PID's integral ``xi``) become arrays with a leading axis of
    ``runs``; the returned ``{name: array}`` is each one's start (theta0, zeros).
    ``theta0`` (runs, 9), if given, is each run's own start of ``theta_hat`` (returned as
    that).
    """
    names = dict.fromkeys(('theta_hat', 'W') + tuple(controller.state_names))
    start = {name: np.array(getattr(controller, name), float) for name in names}
    for name, value in start.items():
        setattr(controller, name, np.repeat(value[None], runs, axis=0))
    if theta0 is not None:
        start['theta_hat'] = np.array(theta0, float)
        controller.theta_hat = start['theta_hat'].copy()
    return start


class BatchSupervisor:
    """
    The safety supervisor of N runs (see the module docstring).

    Parameters
    ----------
    supervisor : Supervisor
        A fresh single supervisor: its controller (whose estimates become (N, 9) and
        (N, 3 (2h + 1), 3), a PID's integral (N, 3): :func:`tile_state`) and its limits
        are the batch's.
    runs : int
        N.
    held : numpy.ndarray of bool, shape (N,), optional
        Runs whose estimates never move: the unadapted law's in a group of the paper's law
        (``batch.ControlGroup``), as ``FixedBackstepping`` holds its own.
    theta0 : numpy.ndarray, shape (N, 9), optional
        Each run's start of ``theta_hat`` where they differ (the unadapted law's nominal
        model beside the paper's law's theta0): where a reset sets it back.

    Attributes
    ----------
    frozen, saturated, actuator_limited : numpy.ndarray of bool, shape (N,)
        Each run's latches, as the single supervisor's.
    counts : dict of numpy.ndarray of int, shape (N,)
        ``non_finite``, ``implausible``, ``frozen``, ``saturated``, ``actuator_limited``.

    """

    def __init__(self, supervisor, runs, held=None, theta0=None):
        self.controller, self.limits = supervisor.controller, supervisor.limits
        self.held = held
        self.n = int(runs)
        self._initial = tile_state(self.controller, self.n, theta0)
        self.frozen = np.zeros(self.n, bool)
        self.saturated = np.zeros(self.n, bool)
        self.actuator_limited = np.zeros(self.n, bool)
        self.counts = {k: np.zeros(self.n, int) for k in (
            'non_finite', 'implausible', 'frozen', 'saturated', 'actuator_limited')}

    def _reset(self, runs):
        """Set the estimates of ``runs`` (bool, (N,)) back to their start (theta0, zeros)."""
        c = self.controller
        for name, start in self._initial.items():
            setattr(c, name, _where_runs(runs, start, getattr(c, name)))
        last = getattr(c, '_last_rates', None)
        if last is not None:  # trapezoidal: as the single reset, no rates of before
            c._last_rates = (last[0], last[1], rows_with_rates(last, self.n) & ~runs)

    def step(self, dt, eta, nu, reference, feedforward=None):
        """
        Return every run's tau (N, 3; body FRD), finite and within the limits.

        ``feedforward`` (N, 3; N, N, N m, body FRD), if given: each run's estimated
        environment wrench, taken off its command before the limits (the single
        supervisor's).
        """
        c, lim = self.controller, self.limits
        # A run with a non-finite input gets zero and keeps its estimates, as the single
        # supervisor (the controller refuses it before the estimates): evaluated at zero.
        # Each mask below is None where no run is in it, as nearly always: one sum or
        # maximum of the batch says so (ndarray's own reductions: numpy's functions add a
        # dispatch a call, at every step).
        bad_input = None
        if not math.isfinite(eta.sum() + nu.sum()):  # (or a sum overflowed: looked at)
            bad_input = _some(~(np.isfinite(eta).all(axis=1) & np.isfinite(nu).all(axis=1)))
        if bad_input is not None:
            eta = np.where(bad_input[:, None], 0.0, eta)
            nu = np.where(bad_input[:, None], 0.0, nu)
            # What such a run's controller has, kept whole (the reconstruction's filters
            # run even where its estimates hold; the trapezoidal rule's rates of before):
            # the single controller refuses the input.
            before = {name: getattr(c, name) for name in c.state_names}
            rates_before = getattr(c, '_last_rates', None)
        hold = self.frozen | self.saturated | self.actuator_limited
        if bad_input is not None:
            hold |= bad_input
        if self.held is not None:
            hold |= self.held
        with np.errstate(over='ignore', invalid='ignore'):
            tau = c.step(dt, eta, nu, reference, adapt=~hold)
        law = c.last
        if bad_input is not None:
            for name, value in before.items():
                setattr(c, name, _where_runs(bad_input, value, getattr(c, name)))
            now = getattr(c, '_last_rates', None)
            if now is not None:
                old = now if rates_before is None else rates_before
                c._last_rates = (_where_runs(bad_input, old[0], now[0]),
                                 _where_runs(bad_input, old[1], now[1]),
                                 np.where(bad_input, rows_with_rates(rates_before, self.n),
                                          rows_with_rates(now, self.n)))
        non_finite = None
        if not math.isfinite(tau.sum()):
            non_finite = ~np.isfinite(tau).all(axis=1)
            if bad_input is not None:
                non_finite &= ~bad_input
            non_finite = _some(non_finite)
            if non_finite is not None:
                self._reset(non_finite)
        # The runs that did not go on past the first check (None: every run went on).
        stopped = (non_finite if bad_input is None else bad_input if non_finite is None
                   else non_finite | bad_input)
        theta, W = c.theta_hat, c.W
        bad = None
        if (np.abs(theta).max() > lim.max_parameter_estimate
                or (W[0].size and np.abs(W).max() > lim.max_fourier_weight)):
            bad = ((np.abs(theta).max(axis=1) > lim.max_parameter_estimate)
                   | ((np.abs(W).max(axis=(1, 2)) > lim.max_fourier_weight) if W[0].size
                      else np.zeros(self.n, bool)))
            bad = _some(bad if stopped is None else bad & ~stopped)
        if bad is not None:
            self._reset(bad)
            if isinstance(c, AdaptiveController):  # the PID's Yd and phi are zero
                tau = np.where(bad[:, None], control_from(law, c.theta_hat, c.W), tau)
            elif isinstance(c, Du2018):
                tau = np.where(bad[:, None], c.command(law, c.theta_hat, c.W), tau)
        z1 = np.abs(law.z1)
        er = lim.max_tracking_error
        # Frozen beyond the limit, released once every error is below half of it.
        frozen = (z1 > er).any(axis=1)
        if self.frozen.any():
            frozen |= self.frozen & ~(z1 < 0.5 * er).all(axis=1)
        if stopped is not None:
            frozen = np.where(stopped, self.frozen, frozen)
        self.frozen = frozen
        self.counts['frozen'] += frozen if stopped is None else frozen & ~stopped
        if feedforward is not None:  # off the law's command, whichever made it, then limited
            tau = tau - feedforward
        wr = lim.max_wrench
        clipped = np.minimum(np.maximum(tau, -wr), wr)  # np.clip's values, NaN kept
        saturated = ((tau > wr) | (tau < -wr)).any(axis=1)
        if stopped is not None:
            saturated &= ~stopped
            if bad_input is not None:
                saturated = np.where(bad_input, self.saturated, saturated)
            self.counts['non_finite'] += stopped
        self.saturated = saturated
        self.counts['saturated'] += saturated if bad_input is None else saturated & ~bad_input
        if bad is not None:
            self.counts['implausible'] += bad
        return clipped if stopped is None else np.where(stopped[:, None], 0.0, clipped)

    def report_actuation(self, commanded, achieved):
        """Tell every run's supervisor what its thrusters gave of its command (N, 3)."""
        limit = self.limits.anti_windup_threshold
        if limit <= 0.0:
            self.actuator_limited[:] = False
            return
        size = np.sqrt(np.sum(commanded * commanded, axis=1))
        r = commanded - achieved
        self.actuator_limited = np.sqrt(np.sum(r * r, axis=1)) > limit * np.maximum(size, 1e-9)
        self.counts['actuator_limited'] += self.actuator_limited


def _some(runs):
    """Return the mask ``runs`` (N,), or None where it holds no run."""
    return runs if runs.any() else None


def _where_runs(runs, value, now):
    """Return ``now`` (N, ...) with the rows of ``runs`` (bool, (N,)) from ``value``."""
    return np.where(runs.reshape((-1,) + (1,) * (now.ndim - 1)), value, now)
