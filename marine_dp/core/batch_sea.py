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
The sea of a batch of runs: the slowly varying parts and the waves of N runs as arrays.

A :class:`~marine_dp.core.environment.Sea` has two parts.  The slowly varying one (the
current's and the gusts' Gauss-Markov processes, the wind force, the wave drift) is
updated every ``environment.update_period`` and held between.  :class:`BatchSea` takes
each run's Sea as it was built (its constants, its generators) and advances the
processes of all runs at once (:class:`BatchProcesses`): every run draws its random
numbers from its single run's generators in its single run's order, a block of steps
ahead (a generator's block of normals is its sequence of single draws).  The current's
velocity, the wind force, the apparent wind and the wave drift of all runs are one call
each of the single run's functions (``current_velocity``, ``wind_force``,
``apparent_wind``, ``drift_wrench``) on arrays, and so are the first-order wave motion
and the elevation the sensors see (``wave_motion``, ``wave_elevation``).  The fast part,
the hull terms and the current through the relative velocity, is evaluated at every RK4
stage: :meth:`begin_step` gives the plant what it holds over the step, and the compiled
plant step (:mod:`marine_dp.core.compiled`) evaluates ``model._hull_wrench`` for each
run.  So there is one formula of each.  The runs may differ in their sea (wind, waves and
current), as DP capability's Level 3 batches them: only the vessel's constants are
shared.  The runs' own Sea objects are not advanced.
"""

import numpy as np

from marine_dp.core.environment import (apparent_wind, current_velocity, drift_wrench,
                                        environment_sum, gauss_markov_factors,
                                        gauss_markov_step, wave_elevation, wave_motion,
                                        wind_force)
from marine_dp.core.errors import NotInBatch


class BatchProcesses:
    """
    Gauss-Markov processes of N runs, ``k`` a run, advanced together by ``h`` s a step.

    Parameters
    ----------
    processes : sequence of (sequence of GaussMarkov or None)
        Per run, its ``k`` processes in the order its single run steps them, which share
        one generator; None for a run without them (its values stay 0).
    k : int
        Processes per run.
    h : float
        The step (s).

    Attributes
    ----------
    value : numpy.ndarray, shape (N, k)
        The processes' values now.

    """

    #: Steps of normals drawn ahead from each generator at a time.
    BLOCK = 256

    def __init__(self, processes, k, h):
        n = len(processes)
        self.value, self.mean = np.zeros((n, k)), np.zeros((n, k))
        self._a, self._g = np.zeros((n, k)), np.zeros((n, k))  # 0, 0: the value stays mean
        self._active = np.zeros((n, k), bool)
        self._rngs = [None] * n
        for i, procs in enumerate(processes):
            if procs is None:
                continue
            for j, p in enumerate(procs):
                self.value[i, j], self.mean[i, j] = p.value, p.mean
                if p.sigma > 0.0:
                    self._a[i, j], self._g[i, j] = gauss_markov_factors(p.sigma, p.T, h)
                    self._active[i, j] = True
                    self._rngs[i] = p.rng
        self._normals = np.zeros((self.BLOCK, n, k))
        self._used = self.BLOCK

    def step(self):
        """Advance every process by one step of ``h`` (by :func:`gauss_markov_step`)."""
        if self._used == self.BLOCK:
            for i, rng in enumerate(self._rngs):
                if rng is not None:
                    cols = self._active[i]
                    self._normals[:, i, cols] = rng.standard_normal((self.BLOCK, cols.sum()))
            self._used = 0
        n = self._normals[self._used]
        self._used += 1
        self.value = gauss_markov_step(self.value, self.mean, self._a, self._g, n)

    def reset(self, runs, column, values):
        """Set the mean and the value of process ``column`` to ``values`` in ``runs``."""
        self.mean[runs, column] = self.value[runs, column] = values


class BatchSea:
    """
    The seas of N runs (see the module docstring).

    Parameters
    ----------
    seas : sequence of Sea
        One per run, fresh (as ``Scenario.sea()`` gives them), of one vessel and one
        ``environment.update_period``; they may differ in their seeds and their wind,
        waves and current, with waves in every run or in none.

    Raises
    ------
    NotInBatch
        ``vessel_sim.waves.hs``: waves in some runs and not in others.

    """

    def __init__(self, seas):
        self.seas = list(seas)
        self.hull = self.seas[0].hull
        self.n = len(self.seas)
        waves = [sea.waves for sea in self.seas]
        if any((w is None) != (waves[0] is None) for w in waves):
            raise NotInBatch('vessel_sim.waves.hs', 'waves in some runs of a batch and not '
                                                    'in others')
        self.waves = None
        if waves[0] is not None:
            w = waves[0]
            self.waves = {name: np.array([getattr(v, name) for v in waves])
                          for name in ('amplitude', 'omega', 'phase', 'direction', 'k',
                                       '_cos', '_sin', '_yaw_sin', '_yaw_cos')}
            self.waves['amplitude_rao'] = np.array([v.amplitude * v.rao for v in waves])
            d = self.waves['direction']
            if np.all(d == d[:, :1]):  # long-crested: each run's drift shapes taken once
                self.waves['direction'] = d[:, :1]
            self._wave_constants = (w.drift_coefficients(), w.L)
        self._clock = self.seas[0]  # one update period for all
        h = self._clock.update_period
        currents = [sea.current for sea in self.seas]
        self._currents = BatchProcesses(
            [None if c is None else (c.speed, c.direction) for c in currents], 2, h)
        self._current_step = np.array(
            [(np.inf, 0.0, 0.0) if c is None or c.step_at is None else c.step_at
             for c in currents], float)  # (N, 3): t (s), speed (m/s), direction (rad)
        winds = [sea.wind for sea in self.seas]
        self._gusts = BatchProcesses([None if w is None else (w.speed,) for w in winds], 1, h)
        self._has_wind = np.array([w is not None for w in winds])
        constants = np.array([(0.0,) * 7 if w is None else
                              (w.direction_from, w.cx, w.cy, w.cn, w.A_F, w.A_L, w.L)
                              for w in winds]).T
        self._wind_from = constants[0]
        self._wind_constants = (tuple(constants[1:4]), *constants[4:])
        self._current = (np.zeros(self.n), np.zeros(self.n))
        self._env = (np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))
        self._held = np.zeros((5, self.n))

    def begin_step(self, t, x, h):
        """
        Update what is due at ``t``; return ``(hull, env)``, what the plant holds over the step.

        ``x`` is the batch's state, (6, N).  As each run's ``Sea.begin_step``: the
        processes step (after the first update), the current's step change applies, then
        the current's velocity and the wind and drift forces are taken.  ``hull`` is the
        hull terms' constants, ``env`` (5, N) every run's ``(north, east, X, Y, N)``: the
        current's world velocity (m/s) and tau_env (body FRD; N, N, N m).
        """
        if self._clock.due(t):
            self._clock.schedule_after(t)
            c = self._currents
            if t > 0.0:
                c.step()
                self._gusts.step()
            change = t >= self._current_step[:, 0] - 1e-12
            if change.any():
                c.reset(change, 0, self._current_step[change, 1])
                c.reset(change, 1, self._current_step[change, 2])
                self._current_step[change, 0] = np.inf
            self._current = current_velocity(np.maximum(c.value[:, 0], 0.0), c.value[:, 1],
                                             np.cos, np.sin)
            a = self.apparent_wind(x[2], x[3], x[4])
            wind = wind_force(a, *self._wind_constants, np.cos, np.sin, np.arctan2)
            wind = tuple(np.where(self._has_wind, f, 0.0) for f in wind)
            waves = (0.0, 0.0, 0.0)
            if self.waves is not None:
                w = self.waves
                waves = drift_wrench(w['amplitude'], w['omega'], w['phase'], w['direction'],
                                     *self._wave_constants, t, x[2][:, None])
            self._env = environment_sum(wind, waves)
            self._held = np.array(np.broadcast_arrays(*self._current, *self._env), float)
        return self.hull.constants, self._held

    def wave_motion(self, t, psi):
        """
        Return every run's first-order wave motion ``[x, y, psi]`` (NED; 3 arrays (N,)).

        ``t`` of shape (K, 1, 1) with ``psi`` (K, N) gives arrays (K, N); ``psi`` None the
        horizontal ``[x, y]`` alone (:func:`~marine_dp.core.environment.wave_motion`).
        """
        if self.waves is None:
            return (0.0, 0.0, 0.0)
        w = self.waves
        return wave_motion(w['amplitude_rao'], w['omega'], w['phase'], w['_cos'], w['_sin'],
                           w['_yaw_sin'], w['_yaw_cos'], t, psi)

    def wave_motion_series(self, t, psi=None):
        """
        Return every run's first-order wave motion at the times ``t`` (K,), (K, N, 3).

        ``psi`` (K, N) the headings (rad) then; None for the horizontal ``[x, y]`` alone,
        (K, N, 2).  Each entry is :meth:`wave_motion`'s at its time and heading, taken a
        block of times at a time (a record's, after its run).
        """
        w = self.waves
        t = np.asarray(t, float)
        out = np.empty((t.size, self.n, 2 if psi is None else 3))
        if w is None:
            out.fill(0.0)
            return out
        block = max(1, (1 << 14) // w['omega'].size)  # arrays of 128 KiB: in the cache
        for i in range(0, t.size, block):
            rows = slice(i, i + block)
            out[rows] = np.stack(self.wave_motion(t[rows, None, None],
                                                  None if psi is None else psi[rows]), axis=-1)
        return out

    def elevation(self, t):
        """Return the wave elevation at every run's vessel (m, up; (N,)), 0 without waves."""
        if self.waves is None:
            return 0.0
        w = self.waves
        return wave_elevation(w['amplitude'], w['omega'], w['phase'], t)

    def apparent_wind(self, psi, u, v):
        """Return every run's apparent wind (m/s, body FRD): two arrays (N,); -u, -v calm."""
        a = apparent_wind(np.maximum(self._gusts.value[:, 0], 0.0), self._wind_from, psi, u, v,
                          np.cos, np.sin)
        return np.where(self._has_wind, a[0], -u), np.where(self._has_wind, a[1], -v)
