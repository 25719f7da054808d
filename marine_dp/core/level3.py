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
DP capability, DNV-ST-0111 Level 3: the Level-1 environment in the time domain.

A trial is the whole offline loop (:class:`~marine_dp.core.simulation.SampledLoop`): the
tuned controller and its supervisor, the thrust allocation, the thrusters' dynamics, the
sensors and the state estimator, in a sea of the Level-1 table at wind speed ``V`` from one
direction (wind with gusts, JONSWAP waves with their slowly varying drift, current,
co-linear), the vessel holding the origin at heading north, one thruster failed from the
start or none.  It holds when after ``warmup`` s its low-frequency position stays within
``position_limit`` m of the setpoint and its heading within ``heading_limit`` deg, to the
end.  An environment holds when every seed's trial does; the limit per direction is found
by bisection of ``V`` (:mod:`marine_dp.cli.capability` runs the rounds on a process pool or
a Dask scheduler, a round's trials of a case as batches: :func:`run_batch_job`).

The package's choices (the standard leaves them to the analyst; every result says them):
:data:`CHOICES` and the defaults of :class:`Criteria`.
"""

import math

import numpy as np

from marine_dp.core.errors import ConfigError

#: JONSWAP (gamma 3.3): the peak period from the table's zero-crossing period.
TP_OVER_TZ = 1.286

#: The gusts' standard deviation as a share of the mean wind speed.
GUST_RATIO = 0.125

CHOICES = {
    'loop': 'the offline loop of the scenario files: controller and supervisor, '
            'allocation, thruster dynamics, sensors and the state estimator',
    'sea': 'the Level-1 table at the wind speed: wind (Gauss-Markov gusts, sigma '
           f'{GUST_RATIO} of the mean), long-crested JONSWAP waves (gamma 3.3, Tp = '
           f'{TP_OVER_TZ} Tz) with their slowly varying drift, current; co-linear',
    'estimator': "the state estimator's wave model told the table's Hs and Tp",
    'failure': 'the failed thruster stuck at zero from t = 0, and known to the allocation '
               '(allocation.unavailable)',
    'holds': 'every seed stays within the position and heading limits after the warm-up',
}


class Criteria:
    """
    When a trial holds, and how the limit is searched.

    Parameters
    ----------
    position_limit : float
        m: the largest horizontal distance from the setpoint after the warm-up.
    heading_limit : float
        deg: the largest heading error after the warm-up.
    warmup, duration : float
        s: the start-up transient left out, and the whole trial.
    seeds : int
        Trials per environment (seeds 0 .. seeds-1).
    bisections : int
        Halvings of each direction's bracket.

    """

    def __init__(self, position_limit=5.0, heading_limit=3.0, warmup=300.0, duration=1200.0,
                 seeds=3, bisections=5):
        for name, value in (('--position-limit', position_limit),
                            ('--heading-limit', heading_limit), ('--duration', duration)):
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(name, f'must be > 0, got {value}')
        if not 0.0 <= warmup < duration:
            raise ConfigError('--warmup', f'must be within [0, --duration {duration}), '
                                          f'got {warmup}')
        for name, value in (('--seeds', seeds), ('--bisections', bisections)):
            if not (isinstance(value, int) and value >= 1):
                raise ConfigError(name, f'must be an integer >= 1, got {value}')
        self.position_limit, self.heading_limit = float(position_limit), float(heading_limit)
        self.warmup, self.duration = float(warmup), float(duration)
        self.seeds, self.bisections = seeds, bisections

    def as_dict(self):
        """Return the criteria as the result records them."""
        return {'position_limit_m': self.position_limit,
                'heading_limit_deg': self.heading_limit, 'warmup_s': self.warmup,
                'duration_s': self.duration, 'seeds': self.seeds,
                'bisections': self.bisections}


def environment_overrides(loads, V, direction_deg, failed=''):
    """
    Return the ``{node: {parameter: value}}`` of the Level-1 sea at ``V`` from a direction.

    ``loads``: the vessel's :class:`~marine_dp.core.capability.Loads` (its table, at the
    vessel's scale); ``V`` m/s at that scale.
    """
    hs, tz, uc = loads.environment(V)
    beta = math.radians(direction_deg)
    tp = TP_OVER_TZ * tz if tz > 0.0 else 1.0
    sim = {'environment.sea_state': '', 'wind.speed': float(V), 'wind.direction': beta,
           'wind.gust_sigma': GUST_RATIO * float(V), 'waves.hs': hs, 'waves.tp': tp,
           'waves.gamma': 3.3, 'waves.direction': beta, 'waves.spreading': 0.0,
           'current.speed': uc, 'current.direction': beta + math.pi,
           'thrusters.failure': failed, 'thrusters.failure_time': 0.0}
    est = {'waves.sea_state': '', 'waves.hs': hs, 'waves.tp': tp if hs > 0.0 else 0.0}
    alloc = {'allocation.unavailable': [failed or '']}
    return {'vessel_sim': sim, 'state_estimator': est, 'thrust_allocator': alloc}


def excursions(trace, warmup):
    """Return ``(largest distance m, largest |heading error| deg)`` after ``warmup`` s."""
    after = trace.t >= warmup
    z = trace.z1[after]
    if not len(z):
        return 0.0, 0.0
    return (float(np.max(np.hypot(z[:, 0], z[:, 1]))),
            math.degrees(float(np.max(np.abs(z[:, 2])))))


def run_trial(files, overrides, seed, criteria):
    """
    Run one Level-3 trial; return ``(held, largest distance m, largest heading error deg)``.

    ``files``: the params files (paper.yaml, the vessel, the scenario, the controller);
    ``overrides``: :func:`environment_overrides`; the seed sets the sea, the gusts and the
    sensors' noise.
    """
    from marine_dp.core.evaluation import seeded_sections
    from marine_dp.core.simulation import SampledLoop, Scenario
    sc = Scenario.from_file(files, seeded_sections(overrides, seed))
    return judge(SampledLoop(sc).run(criteria.duration), criteria)


def judge(trace, criteria):
    """Return ``(held, largest distance m, largest heading error deg)`` of a trial's trace."""
    distance, heading = excursions(trace, criteria.warmup)
    held = distance <= criteria.position_limit and heading <= criteria.heading_limit
    return held, distance, heading


def run_batch_job(jobs):
    """
    Run trials of a bisection round as one batch (the batch engine's task).

    ``jobs``: :func:`run_job`'s, of one case (one failure) and one set of criteria, in any
    directions, wind speeds and seeds: their seas differ, and each run has its own
    (:class:`~marine_dp.core.batch.BatchLoop`, supervised; each run equals its single run
    to rounding).  Returns ``(engine, [run_job's result per job])``: ``engine`` 'batch',
    or the :class:`~marine_dp.core.errors.NotInBatch` text when the batch engine refused
    them and they ran one at a time.
    """
    from marine_dp.core.batch import BatchLoop, RunOfBatch
    from marine_dp.core.errors import NotInBatch
    from marine_dp.core.evaluation import seeded_sections
    from marine_dp.core.simulation import Scenario
    criteria = jobs[0][5]
    try:
        loop = BatchLoop([Scenario.from_file(files, seeded_sections(overrides, seed))
                          for _, _, seed, files, overrides, _ in jobs], supervised=True)
    except NotInBatch as exc:
        return str(exc), [run_job(job) for job in jobs]
    out = loop.run(criteria.duration, record=('z1',))
    return 'batch', [(key, V, seed, judge(RunOfBatch(out, j), criteria))
                     for j, (key, V, seed, *_) in enumerate(jobs)]


def run_job(job):
    """
    Run one trial of a bisection round (what a process pool or Dask is sent).

    ``job = (key, V, seed, files, overrides, criteria)``; returns ``(key, V, seed, (held,
    distance, heading))`` of :func:`run_trial`.
    """
    key, V, seed, files, overrides, criteria = job
    return key, V, seed, run_trial(files, overrides, seed, criteria)
