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
The sea of a batch of runs: each run's own Sea for the current and the wind, the rest as arrays.

A :class:`~marine_dp.core.environment.Sea` has two parts.  The slowly varying one (the
current's and the gusts' Gauss-Markov processes, the wind force, the wave drift) is
updated every ``environment.update_period`` and held between.  :class:`BatchSea` keeps
each run's own Sea and, when an update is due, advances its current and gusts and takes
its wind force one run after the other (``Sea.update_current_and_wind``), so every run
draws its random numbers in its single run's order, from its single run's generators;
the wave drift of all runs is one call of ``drift_wrench`` on their components stacked
as (N, n) arrays, and so are the first-order wave motion and the elevation the sensors
see (``wave_motion``, ``wave_elevation``).  The fast part, the hull terms and the current
through the relative velocity, is evaluated at every RK4 stage: :meth:`extra_now`
evaluates ``HullTerms.wrench`` once for all runs, on arrays.  So there is one formula of
each.  The runs may differ in their sea (wind, waves and current), as DP capability's
Level 3 batches them: only the vessel's constants are shared.
"""

import numpy as np

from marine_dp.core.environment import (drift_wrench, environment_sum, wave_elevation,
                                        wave_motion)
from marine_dp.core.errors import NotInBatch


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
                                       '_cos', '_sin')}
            self.waves['amplitude_rao'] = np.array([v.amplitude * v.rao for v in waves])
            self._wave_constants = (w.drift_coefficients(), w.L)
        self._current = (np.zeros(self.n), np.zeros(self.n))
        self._env = (np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))

    def begin_step(self, t, x, h):
        """
        Update what is due at ``t``; return ``extra(x)`` for the RK4 stages.

        ``x`` is the batch's state, six arrays of shape (N,).
        """
        if self.seas[0].due(t):  # one update period for all
            for i, sea in enumerate(self.seas):
                sea.update_current_and_wind(t, [xj[i] for xj in x])
                sea.schedule_after(t)
            current = np.array([sea.current_world() for sea in self.seas])
            wind = np.array([sea.tau_wind for sea in self.seas])
            self._current = (current[:, 0], current[:, 1])
            waves = (0.0, 0.0, 0.0)
            if self.waves is not None:
                w = self.waves
                waves = drift_wrench(w['amplitude'], w['omega'], w['phase'], w['direction'],
                                     *self._wave_constants, t, x[2][:, None])
            self._env = environment_sum((wind[:, 0], wind[:, 1], wind[:, 2]), waves)
        return self.extra_now

    def extra_now(self, x):
        """Return the hull, current and environment wrench ``d'`` of every run at ``x``."""
        e = self.hull.wrench(x, self._current, np.cos, np.sin, np.abs)
        te = self._env
        return (e[0] - te[0], e[1] - te[1], e[2] - te[2])

    def wave_motion(self, t, psi):
        """Return every run's first-order wave motion ``[x, y, psi]`` (NED; 3 arrays (N,))."""
        if self.waves is None:
            return (0.0, 0.0, 0.0)
        w = self.waves
        return wave_motion(w['amplitude_rao'], w['omega'], w['phase'], w['_cos'], w['_sin'],
                           w['k'], w['direction'], t, psi[:, None])

    def elevation(self, t):
        """Return the wave elevation at every run's vessel (m, up; (N,)), 0 without waves."""
        if self.waves is None:
            return 0.0
        w = self.waves
        return wave_elevation(w['amplitude'], w['omega'], w['phase'], t)

    def apparent_wind(self, psi, u, v):
        """Return every run's apparent wind (m/s, body FRD): two arrays (N,), run by run."""
        a = np.array([sea.apparent_wind(psi[i], u[i], v[i]) for i, sea in enumerate(self.seas)])
        return a[:, 0], a[:, 1]
