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
A controller process that dies and is started again, as the offline loop models it.

What the nodes do (docs/nodes.md, dp_controller; the launch files' ``respawn``): the
controller's process ends at ``kill_time``; vessel_sim applies its last wrench until
``wrench_timeout``, then zero; the new process answers from ``restart_time`` on, with a
fresh controller that starts from theta0, or, with ``snapshot.file``, from the snapshot
the dead one last wrote (one every ``snapshot_period`` of stamps, the first at the first
step).  :class:`~marine_dp.core.simulation.SampledLoop` takes a :class:`ControllerRestart`
and runs exactly that; the state estimator, a process of its own, runs on throughout,
given the last wrench the controller sent.
"""

import math

import numpy as np

from marine_dp.core.controller import adaptive_state, restore_adaptive_state
from marine_dp.core.errors import ConfigError
from marine_dp.core.evaluation import trial_scenario
from marine_dp.core.simulation import SampledLoop


class ControllerRestart:
    """
    The death and restart of the controller in a sampled loop.

    Parameters
    ----------
    kill_time : float
        When the controller's process ends (s): the step at this time is not answered.
    restart_time : float
        When the new process answers its first step (s), > ``kill_time``.
    hold_time : float
        How long vessel_sim applies the last wrench before zero (its ``wrench_timeout``, s).
    snapshot_period : float or None
        The dead controller's ``snapshot.period`` (s): the new one resumes its last
        snapshot; None starts it from theta0.

    """

    def __init__(self, kill_time, restart_time, hold_time=0.5, snapshot_period=None):
        for name, v in (('kill_time', kill_time), ('restart_time', restart_time),
                        ('hold_time', hold_time)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(name, f'must be a finite number >= 0, got {v}')
        if restart_time <= kill_time:
            raise ConfigError('restart_time', f'must be after kill_time {kill_time}, got '
                                              f'{restart_time}')
        if snapshot_period is not None and not (math.isfinite(snapshot_period)
                                                and snapshot_period > 0.0):
            raise ConfigError('snapshot_period', f'must be > 0, got {snapshot_period}')
        self.kill_time = float(kill_time)
        self.restart_time = float(restart_time)
        self.hold_time = float(hold_time)
        self.snapshot_period = snapshot_period
        self.snapshot = None        # the last snapshot the dead controller wrote
        self.snapshot_at = None     # its time (s)
        self._steps = None          # (kill, restart, hold end, snapshot) in steps

    def steps(self, period):
        """Return ``(kill, restart, zero from, snapshot every)`` as step counts."""
        if self._steps is None:
            every = (None if self.snapshot_period is None
                     else max(1, int(round(self.snapshot_period / period))))
            kill = int(round(self.kill_time / period))
            self._steps = (kill, int(round(self.restart_time / period)),
                           kill + int(round(self.hold_time / period)), every)
        return self._steps

    def after_step(self, k, controller, period):
        """Keep the snapshot the controller writes after step ``k`` (before it dies)."""
        kill, _, _, every = self.steps(period)
        if every is not None and k < kill and k % every == 0:
            self.snapshot, self.snapshot_at = adaptive_state(controller), k * period

    def restarted(self, supervisor):
        """Return ``supervisor`` (a fresh one) with the snapshot resumed, if there is one."""
        if self.snapshot is not None:
            restore_adaptive_state(supervisor.controller, self.snapshot)
        return supervisor


def restart_trial(scenario, controller, seed, kill_time, downtime=3.5, hold_time=0.5,
                  snapshot_period=5.0, window=150.0):
    """
    Run one suite trial whose controller dies at ``kill_time``; return its errors after.

    Parameters
    ----------
    scenario, controller : dict
        A suite scenario and one of its controllers (:func:`~marine_dp.core.evaluation.
        load_suite`).
    seed : int
        The trial's seed (sea, noise, start), as ``marine_dp_evaluate`` draws it.
    kill_time, downtime, hold_time : float
        When the controller dies (s), how long until the new one answers (s), how long the
        last wrench is held (s).
    snapshot_period : float or None
        The snapshot the new controller resumes; None: from theta0.
    window : float
        The errors are of the ``window`` s from ``kill_time`` (s).

    Returns
    -------
    dict
        ``max_error`` and ``rms_error`` (m, horizontal position: the true pose against the
        reference), and ``rms_before`` over the ``window`` s before the kill.

    """
    restart = ControllerRestart(kill_time, kill_time + downtime, hold_time, snapshot_period)
    loop = SampledLoop(trial_scenario(scenario, controller, seed), restart=restart)
    trace = loop.run(kill_time + window)
    error = np.hypot(trace.z1[:, 0], trace.z1[:, 1])
    after = trace.t >= kill_time
    before = (trace.t >= kill_time - window) & ~after
    return {'max_error': float(error[after].max()),
            'rms_error': float(np.sqrt(np.mean(error[after] ** 2))),
            'rms_before': float(np.sqrt(np.mean(error[before] ** 2)))}
