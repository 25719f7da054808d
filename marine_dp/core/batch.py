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
The batch engine: N runs of the sampled loop stepped together as arrays.

:class:`BatchLoop` is :class:`~marine_dp.core.simulation.SampledLoop` with
``supervised=False`` (the law alone) for N runs at once: the law
(``controller.evaluate_law``, eq. 24 in ``control_from``) and the disturbance
(``model._disturbance_values``) are the single run's own functions, given arrays with one
entry per run instead of floats, and the plant's RK4 step (``model._plant_step``) is the
single run's own, compiled (:mod:`marine_dp.core.compiled`), so there is one formula of
each.  A batch of one equals the single-run loop to 1e-12 (``test/test_batch.py``).

What may differ between the runs: the initial pose and velocity, the disturbance (bias,
amplitudes, frequencies, phases), the seeds, the sea (wind, waves and current, and the
sea the state estimator is told), the GNSS's noise and the thruster that fails, and when,
the reference (each distinct one evaluated once a sample, :meth:`BatchLoop.reference`)
and the controller (its law, gains and limits: the runs of each controller step together
as a :class:`ControlGroup`); everything else (vessel, periods, sensors) is shared, and
a batch of scenarios that differ there is refused naming the parameter (:data:`_PER_RUN`,
:data:`_LOOP_CONTROLLER`; :func:`batch_key` says which scenarios may share a batch).  A
sea (current, wind, waves, the hull terms) runs in a batch
(:class:`~marine_dp.core.batch_sea.BatchSea`), and so do the sensors
(:class:`~marine_dp.core.sensors.Sensors` of the runs' seeds) and the state estimator
(:class:`~marine_dp.core.batch_estimation.BatchEstimator`): with vessel_sim's
``sensors.enabled`` and ``publish_odom`` false the law acts on each run's estimate, as
``SampledLoop`` does.  On thrusters (vessel_sim ``input: thrusters``) the wrench of every
run is allocated at once (:class:`~marine_dp.core.batch_allocation.BatchAllocator`, equal
to each run's DAQP to its tolerance; fixed-direction layouts; an azimuth layout is
allocated run by run, each run's DAQP: ``RunByRunAllocator``) and
the thrusters' dynamics step (N, n) arrays (``ThrusterDynamics``, the single run's).  The
feedforward of each run's estimated environment (``feedforward.enabled``) goes through its
supervisor, as ``SampledLoop``'s.  Every ``controller.type`` runs in a batch: the paper's
law, its unadapted form, the PID and the reconstruction of Du et al. (2018).

With ``supervised`` the law steps through every run's safety supervisor (its resets,
holds and clipping as masks: :class:`~marine_dp.core.batch_safety.BatchSupervisor`), as
``SampledLoop`` does by default.  Without, each run records whether it ever needed it
(:attr:`BatchLoop.supervisor_needed`: a wrench beyond ``safety.max_wrench``, a tracking
error beyond ``safety.max_tracking_error``, or a non-finite value).
"""

import copy
from dataclasses import replace
import json

import numpy as np

from marine_dp.config.files import section
from marine_dp.core.assembly import (actuators_from_params, allocator_from_params,
                                     bias_reset_from_params, estimator_from_params,
                                     observer_from_params, sensors_config)
from marine_dp.core.batch_allocation import BatchAllocator, RunByRunAllocator
from marine_dp.core.batch_estimation import BatchEstimator
from marine_dp.core.baselines import NonlinearPID
from marine_dp.core.batch_safety import BatchSupervisor, tile_state
from marine_dp.core.batch_sea import BatchSea
from marine_dp.core.controller import AdaptiveController
from marine_dp.core.du2018 import Du2018
from marine_dp.core.errors import ConfigError, NotInBatch
from marine_dp.core.kinematics import wrap_angle
from marine_dp.core.compiled import plant_step_runs
from marine_dp.core.model import BatchDisturbance, NO_HULL
from marine_dp.core.observer import pending_of
from marine_dp.core.sensors import Sensors

#: The reference's parameters (trajectory's): each run may have its own
#: (:meth:`BatchLoop.reference` evaluates each distinct one, rows (N, 3)).
_REFERENCE = ('reference.type', 'reference.amplitude', 'reference.frequency',
              'reference.phase', 'reference.ramp_rate', 'reference.yaw_unit',
              'reference.setpoint', 'reference.waypoints', 'reference.move_time')

#: Sections whose parameters every run of a batch must share, but for these names.
#: What the runs of a batch may differ in, besides their seeds: the start, the disturbance,
#: the sea (its wind, waves and current; each run's own Sea), the reference, the sea the
#: state estimator is told (its wave model per run: ``batch_estimation.stack_observers``),
#: the GNSS's noise (``sensors.Channel`` of the runs' sigmas) and the failed thruster
#: (``ThrusterDynamics.fail_per_run``) and the allocator's unavailable ones
#: (``BatchAllocator.dead``).
_PER_RUN = {'vessel_sim': ('initial_eta', 'initial_nu', 'disturbance.type', 'disturbance.bias',
                           'disturbance.amplitude', 'disturbance.frequency',
                           'disturbance.phase', 'environment.sea_state', 'current.speed',
                           'current.direction', 'current.speed_sigma',
                           'current.direction_sigma', 'current.time_constant',
                           'current.step_time', 'current.step_speed', 'current.step_direction',
                           'wind.speed', 'wind.direction', 'wind.gust_sigma',
                           'wind.gust_time_constant', 'waves.hs', 'waves.tp', 'waves.gamma',
                           'waves.direction', 'waves.spreading', 'sensors.gnss.sigma',
                           'thrusters.failure', 'thrusters.failure_time'),
            'trajectory': _REFERENCE,
            'state_estimator': ('waves.sea_state', 'waves.hs', 'waves.tp'),
            'thrust_allocator': ('allocation.unavailable',)}


#: dp_controller's parameters every run of a batch shares: the loop's period and what it
#: does around the law.  The rest (the law, its gains and its limits) may differ: the runs
#: of each controller step together (:class:`ControlGroup`).
_LOOP_CONTROLLER = ('control_period', 'feedforward.enabled', 'actuation_feedback')


def _shared(sections):
    """Return ``{node: {name: value}}`` of ``sections`` that every run of a batch shares."""
    return {node: {name: value for name, value in values.items()
                   if name not in _PER_RUN.get(node, ()) and not name.endswith('seed')
                   and (node != 'dp_controller' or name in _LOOP_CONTROLLER)}
            for node, values in sections.items()}


#: What the unadapted law's runs may differ in from the paper's law's runs they share a
#: group with: it is that law with its estimates held and no Fourier weights
#: (``baselines.FixedBackstepping``), so in the group it is the law with each run's K1 and
#: K2, the weights zero and the estimates held at each run's own theta0.
_JOINS_APART = ('controller.type', 'k1', 'k2', 'harmonics', 'theta0')


def _join_key(section):
    """Return what a law's ``dp_controller`` section must share to join a group."""
    return json.dumps({k: v for k, v in section.items() if k not in _JOINS_APART},
                      sort_keys=True, default=repr)


def _law_groups(scenarios):
    """
    Return ``[(host, runs)]``: each group's runs (indices) and the run it builds from.

    In the order of their first runs.  Runs of one ``dp_controller`` section are a group;
    the unadapted law's join the paper's law's group whose section differs from theirs only
    in :data:`_JOINS_APART`.
    """
    sections = [s.sections['dp_controller'] for s in scenarios]
    laws = [json.dumps(sec, sort_keys=True, default=repr) for sec in sections]
    groups = {}
    for j, law in enumerate(laws):
        groups.setdefault(law, []).append(j)
    hosts = {}
    for law, runs in groups.items():
        if sections[runs[0]]['controller.type'] == 'paper':
            hosts.setdefault(_join_key(sections[runs[0]]), law)
    joined = {}
    for law, runs in groups.items():
        sec = sections[runs[0]]
        host = (hosts.get(_join_key(sec), law) if sec['controller.type'] == 'backstepping'
                else law)
        joined.setdefault(host, []).extend(runs)
    return [(groups[host][0], sorted(runs)) for host, runs in joined.items()]


def _per_run_gains(gains, members):
    """Return a copy of ``gains`` whose K1 and K2 rows hold each member run's, shape (n,)."""
    own = {}
    rows = []
    for m in members:
        law = json.dumps(m.sections['dp_controller'], sort_keys=True, default=repr)
        if law not in own:
            g = m.supervisor().controller.gains
            own[law] = (g.k1_rows, g.K2_rows)
        rows.append(own[law])
    out = copy.copy(gains)
    out.k1_rows = tuple(np.array(v) for v in zip(*(r[0] for r in rows)))
    out.K2_rows = tuple(np.array(v) for v in zip(*(r[1] for r in rows)))
    return out


class ControlGroup:
    """
    The runs of a batch that share one controller: its law, gains, limits and supervisor.

    Parameters
    ----------
    scenario : Scenario
        One of the group's runs (its ``dp_controller`` section is the group's).
    runs : slice or numpy.ndarray of int
        The group's runs in the batch: ``slice(None)`` when it is the whole batch.
    count : int
        How many runs the group has.
    supervised : bool
        Step the law through the runs' safety supervisor (``BatchLoop``'s).
    members : list of Scenario, optional
        Each run's, where the group holds the unadapted law's runs beside the paper's law's
        (``scenario`` one of the latter): each run's K1 and K2, the unadapted law's runs'
        estimates held at their own theta0.

    Attributes
    ----------
    controller : AdaptiveController, NonlinearPID or Du2018
        Its estimates hold a row per run of the group (``batch_safety.tile_state``).
    supervisor : BatchSupervisor or None
        None unsupervised.
    held : numpy.ndarray of bool, shape (count,), or None
        The unadapted law's runs in a group of the paper's law.

    Raises
    ------
    NotInBatch
        ``controller.type``: a controller the batch does not run.

    """

    def __init__(self, scenario, runs, count, supervised, members=None):
        single = scenario.supervisor()
        self.controller = single.controller
        if not isinstance(self.controller, (AdaptiveController, NonlinearPID, Du2018)):
            law = scenario.controller_params['controller.type']
            raise NotInBatch('controller.type', f'{law!r} does not run in a batch (paper, '
                                                'backstepping, pid and du2018 do)')
        self.runs = runs
        self.held = theta0 = None
        if members is not None:
            self.held = np.array([m.controller_params['controller.type'] == 'backstepping'
                                  for m in members])
            self.controller.gains = _per_run_gains(self.controller.gains, members)
            starts = np.array([m.controller_params['theta0'] for m in members], float)
            if np.ptp(starts, axis=0).any():  # the held runs' own nominal model
                theta0 = starts
        self.supervisor = (BatchSupervisor(single, count, self.held, theta0) if supervised
                           else None)
        if not supervised:
            tile_state(self.controller, count, theta0)
        lim = scenario.controller_params
        self._wrench_limit = np.array(lim['safety.max_wrench'])
        self._error_limit = np.array(lim['safety.max_tracking_error'])

    def step(self, period, eta, nu, reference, feedforward=None):
        """
        Return the group's wrenches (n, 3) and whether each run needed the supervisor.

        ``eta``, ``nu`` (n, 3) the group's, ``feedforward`` (n, 3) or None (supervised
        only); the second value is None when supervised (the supervisor acted), else
        whether each run's wrench went beyond ``safety.max_wrench``, its tracking error
        beyond ``safety.max_tracking_error``, or a value was not finite.
        """
        if self.supervisor is not None:
            return self.supervisor.step(period, eta, nu, reference, feedforward), None
        tau = self.controller.step(period, eta, nu, reference,
                                   adapt=True if self.held is None else ~self.held)
        law = self.controller.last  # (NaN compares False: the isfinite term catches it.)
        return tau, (np.any(np.abs(tau) > self._wrench_limit, axis=1)
                     | np.any(np.abs(law.z1) > self._error_limit, axis=1)
                     | ~np.all(np.isfinite(tau), axis=1))


def _check_shared(scenarios):
    first = _shared(scenarios[0].sections)
    for sc in scenarios[1:]:
        for node, values in first.items():
            for name, value in values.items():
                if sc.sections[node].get(name) != value:
                    raise NotInBatch(f'{node}.{name}', 'differs between the runs of a batch '
                                                       '(only the start, the disturbance, the '
                                                       'sea, the GNSS noise, the failure, the '
                                                       'reference, the controller and the '
                                                       'seeds may)')


def batch_key(scenario):
    """
    Return what ``scenario``'s runs share with the others of a batch, as a string.

    Scenarios of equal keys may run in one :class:`BatchLoop` (it may still refuse what it
    does not run at all, as references of their own with the law's normalisation): their
    parameters but for those a run may have of its own (:data:`_PER_RUN`: the start, the
    disturbance, the sea, the GNSS's noise, the failure, the reference; the seeds) are
    equal, and each has a sea with waves, a sea without, or the paper's plant.
    """
    sea = scenario.sea()
    plant = 'paper' if sea is None else ('waves' if sea.waves is not None else 'calm')
    return json.dumps([plant, _shared(scenario.sections)], sort_keys=True, default=repr)


class BatchLoop:
    """
    N sampled closed loops stepped together (see the module docstring).

    Parameters
    ----------
    scenarios : sequence of Scenario
        One per run; they may differ only in the start, the disturbance, the sea (wind,
        waves and current, and the sea the state estimator is told), the GNSS's noise, the
        thruster that fails and when, the reference, the controller, and the seeds.
    control_period, integration_step : float, optional
        As :class:`~marine_dp.core.simulation.SampledLoop`'s.
    supervised : bool
        Step the law through the safety supervisor of every run
        (:class:`~marine_dp.core.batch_safety.BatchSupervisor`), as ``SampledLoop``'s
        default and ``dp_controller`` do; False (the default here) runs the law alone.

    Attributes
    ----------
    x : list of 6 numpy.ndarray, shape (N,)
        The plant states ``[x, y, psi, u, v, r]``, one entry per run.
    groups : list of ControlGroup
        The runs of each controller, in the order of their first runs.
    controller : AdaptiveController, NonlinearPID or None
        The batch's one controller (None when its runs have several: see ``groups``); its
        ``theta_hat`` (N, 9) and ``W`` (N, 3 (2h+1), 3) hold every run's estimates.
    supervisor : BatchSupervisor or None
        Likewise, supervised; None unsupervised.
    supervisor_needed : numpy.ndarray of bool, shape (N,)
        Unsupervised: whether each run ever needed the supervisor (the module docstring).
        Supervised: all False (the supervisor acted).

    """

    def __init__(self, scenarios, control_period=None, integration_step=None,
                 supervised=False):
        if not scenarios:
            raise ConfigError('scenarios', 'a batch needs at least one run')
        _check_shared(scenarios)
        sc = scenarios[0]
        sp = sc.sim_params
        # A group of runs per controller (the unadapted law's in the paper's law's), in the
        # order of their first runs.
        self.groups = []
        for host, runs in _law_groups(scenarios):
            members = [scenarios[j] for j in runs]
            law = members[0].sections['dp_controller']
            joined = any(m.sections['dp_controller'] != law for m in members)
            self.groups.append(ControlGroup(
                scenarios[host], slice(None) if len(runs) == len(scenarios) else np.array(runs),
                len(runs), supervised, members if joined else None))
        one = len(self.groups) == 1
        self.controller = self.groups[0].controller if one else None
        self.supervisor = self.groups[0].supervisor if one else None
        self.scenario = sc
        self.n = len(scenarios)
        # Each distinct reference and its runs; None where they share one (the first's).
        own = {}
        for j, s in enumerate(scenarios):
            key = json.dumps([s.trajectory_params[k] for k in _REFERENCE], default=repr)
            own.setdefault(key, (s.reference, []))[1].append(j)
        self._references = (None if len(own) == 1
                            else [(ref, np.array(runs)) for ref, runs in own.values()])
        if self._references is not None:
            for g in self.groups:
                if getattr(g.controller, 'normalisation', 0.0) > 0.0:
                    raise NotInBatch('dp_controller.adaptation.normalisation',
                                     'runs with references of their own do not run it in a '
                                     'batch')
        self.period = (sc.controller_params['control_period']
                       if control_period is None else float(control_period))
        step = sp['integration_step'] if integration_step is None else integration_step
        self.substeps = max(1, int(round(self.period / step)))
        self.h = self.period / self.substeps
        # dp_controller feedforward.enabled: each run's estimate/feedforward, as SampledLoop
        # takes it (checked below, once the estimator is built).
        self.feedforward = sc.controller_params['feedforward.enabled']
        self._feedforward = None
        if self.feedforward and not supervised:
            raise ConfigError('feedforward.enabled', 'is applied by the safety supervisor: '
                                                     'run the batch supervised')
        self.feedback = supervised and sc.controller_params['actuation_feedback']
        start = np.array([np.concatenate([s.eta0, s.nu0]) for s in scenarios])
        self.x = np.ascontiguousarray(start.T)  # (6, N): a row per state
        self.disturbance = BatchDisturbance([s.disturbance for s in scenarios])
        seas = [s.sea() for s in scenarios]
        if any((sea is None) != (seas[0] is None) for sea in seas):
            raise NotInBatch('vessel_sim.environment', "the paper's plant in some runs of a "
                                                       'batch and a sea in others')
        self.sea = None if seas[0] is None else BatchSea(seas)
        self._bare = (NO_HULL, np.zeros((5, self.n)))  # what the paper's plant holds: nothing
        if self.sea is not None:
            self.sea.begin_step(0.0, self.x, self.h)  # the sea at the start, as the plant's
        self.supervisor_needed = np.zeros(self.n, bool)
        self.k = 0
        # On thrusters: the allocator of every run at once (fixed-direction layouts), and
        # the thrusters' dynamics on (N, n) arrays, as SampledLoop runs them one run.
        self.actuators = actuators_from_params(sp)
        failures = [(s.sim_params['thrusters.failure'], s.sim_params['thrusters.failure_time'])
                    for s in scenarios]
        if self.actuators is not None and len(set(failures)) > 1:  # each run's own
            self.actuators.fail_per_run(*zip(*failures))
        self.allocator = self._angles = None
        #: What the batch says of how it runs its runs, or None: the allocation of an
        #: azimuth layout, run by run.
        self.note = None
        if self.actuators is not None and any(t.kind == 'azimuth'
                                              for t in self.actuators.thrusters):
            # An azimuth layout: each run's own allocator (RunByRunAllocator), its angles.
            self.note = ('allocated run by run in the batch (thrusters.kinds: an azimuth '
                         "layout's limits are not a box)")
            self.allocator = RunByRunAllocator([allocator_from_params(
                self.actuators.thrusters, s.sections['thrust_allocator'], self.period)
                for s in scenarios])
        elif self.actuators is not None:
            single = allocator_from_params(self.actuators.thrusters,
                                           sc.sections['thrust_allocator'], self.period)
            self.allocator = BatchAllocator(single, self.n)
            unavailable = [s.sections['thrust_allocator']['allocation.unavailable']
                           for s in scenarios]
            if any(u != unavailable[0] for u in unavailable):  # each run's own
                names = [t.name for t in self.actuators.thrusters]
                for u in unavailable:
                    for name in u:
                        if name and name not in names:
                            raise ConfigError('allocation.unavailable',
                                              f'{name!r} is not one of {names}')
                self.allocator.dead = np.array([[t in u for t in names] for u in unavailable])
            self._angles = np.tile([t.alpha for t in self.actuators.thrusters], (self.n, 1))
        self.sensors = self.estimator = None
        if sp['sensors.enabled'] and not sp['publish_odom']:
            config = sensors_config(sp)
            sigma = np.array([s.sim_params['sensors.gnss.sigma'] for s in scenarios])
            if np.ptp(sigma) > 0.0:  # a GNSS of each run's own noise
                if not np.all(sigma > 0.0):
                    raise NotInBatch('vessel_sim.sensors.gnss.sigma', 'zero in some runs of a '
                                                                      'batch and not in others')
                config = replace(config, gnss=replace(config.gnss, sigma=sigma))
            self.sensors = Sensors(config, [s.sim_params['environment.seed'] for s in scenarios])
            p = section(sc.sections, 'state_estimator',
                        'vessel_sim runs on its sensors without odometry (sensors.enabled '
                        'true, publish_odom false): the state estimator closes the loop')
            est = estimator_from_params(p)
            resets = (None if est.observer.bias_reset is None
                      else [bias_reset_from_params(p) for _ in scenarios])
            told = [s.sections['state_estimator'] for s in scenarios]
            observers = (None if all(q == told[0] for q in told[1:])
                         else [observer_from_params(q) for q in told])
            self.estimator = BatchEstimator(est, self.n, resets, observers)
            self._period_ns = int(round(self.period * 1e9))
            self._tau = np.zeros((self.n, 3))
        if self.feedforward and (self.estimator is None
                                 or not self.estimator.feedforward_terms):
            raise ConfigError('feedforward.enabled', 'needs the state estimator with a '
                                                     'feedforward.* term on (and vessel_sim '
                                                     'on its sensors, publish_odom false)')

    @property
    def t(self):
        """Time of the current sample (s)."""
        return self.k * self.period

    def _estimate(self):
        """Sample every run's sensors, step the estimator; return its (eta, nu), (N, 3) each."""
        k, x, sea = self.k, self.x, self.sea
        # The plant's time as SampledLoop's VesselSimulator keeps it (the last start + period).
        ts = 0.0 if k == 0 else (k - 1) * self.period + self.period
        wave = (0.0, 0.0, 0.0) if sea is None else (lambda: sea.wave_motion(ts, x[2]))
        elevation = 0.0 if sea is None else (lambda: sea.elevation(ts))
        wind = None if sea is None else (lambda: sea.apparent_wind(x[2], x[3], x[4]))
        stamp = k * self._period_ns
        pending = pending_of(self.sensors.sample(ts, x[0:3], x[3:6], wave, elevation, wind),
                             stamp, ts)
        estimate = self.estimator.step(stamp, self._tau, pending)
        if estimate is None:
            raise ConfigError('state_estimator', f'no GNSS fix and heading by t = {ts} s: '
                                                 'the estimator cannot start')
        if self.feedforward:
            self._feedforward = self.estimator.feedforward(stamp)
        return estimate

    def reference(self, t):
        """
        Return ``(eta_d, eta_d_dot, eta_d_ddot)`` at ``t`` (s).

        Each (3,) where the runs share one reference; else (N, 3), each run's own.
        """
        if self._references is None:
            return self.scenario.reference(t)
        out = (np.empty((self.n, 3)), np.empty((self.n, 3)), np.empty((self.n, 3)))
        for ref, runs in self._references:
            for rows, value in zip(out, ref(t)):
                rows[runs] = value
        return out

    def _control(self, eta, nu, reference):
        """Return every run's wrench (N, 3): each group's controller on its runs."""
        ff = self._feedforward
        if len(self.groups) == 1:
            tau, needed = self.groups[0].step(self.period, eta, nu, reference, ff)
            if needed is not None:
                self.supervisor_needed |= needed
            return tau
        tau = np.empty((self.n, 3))
        own = self._references is not None
        for g in self.groups:
            ref = tuple(r[g.runs] for r in reference) if own else reference
            tau[g.runs], needed = g.step(self.period, eta[g.runs], nu[g.runs], ref,
                                         None if ff is None else ff[g.runs])
            if needed is not None:
                self.supervisor_needed[g.runs] |= needed
        return tau

    def step(self):
        """Run one control period of every run; return ``(t, eta, nu, reference, tau)``."""
        t = self.t
        eta = np.array(self.x[0:3]).T
        nu = np.array(self.x[3:6]).T
        ref = self.reference(t)
        if self.estimator is None:
            tau = self._control(eta, nu, ref)
        else:  # the law acts on the estimate; eta, nu stay the truth (recorded)
            tau = self._control(*self._estimate(), ref)
            self._tau = tau
        u = np.ascontiguousarray(tau.T)
        actuators = self.actuators
        if actuators is not None:
            thrust, self.achieved = self.allocator.allocate(tau)
            if self.feedback:  # the anti-windup, as dp_controller reads wrench/achieved
                for g in self.groups:
                    g.supervisor.report_actuation(tau[g.runs], self.achieved[g.runs])
            actuators.set_command(thrust, self.allocator.angles if self._angles is None
                                  else self._angles)
        x, h, params, sea = self.x, self.h, self.scenario.params, self.sea
        d = np.empty((3, 3, self.n))
        values = self.disturbance.values
        for i in range(self.substeps):
            if actuators is not None:
                u = np.array(actuators.step(t + i * h, h), float).reshape(3, self.n)
            held = self._bare if sea is None else sea.begin_step(t + i * h, x, h)
            for stage, ts in enumerate((t + i * h, t + i * h + 0.5 * h, t + i * h + h)):
                d[stage] = np.reshape(values(ts), (3, -1))
            x = plant_step_runs(x, u, d, h, params, held)
        self.x = x
        self.k += 1
        return t, eta, nu, ref, tau

    def run(self, duration, record=True):
        """
        Run every run for ``duration`` s; return a dict of arrays (n samples, N runs, ...).

        Keys ``t`` (n,), ``eta``, ``nu``, ``z1``, ``tau`` (n, N, 3), ``theta_hat``
        (n, N, p: p the most estimates of the batch's controllers, 9 for the paper's law
        and 18 for the reconstruction of Du et al.; NaN beyond a run's own), on
        thrusters ``thrust`` (n, N, thrusters: the commands) and ``limited`` (n, N), in a
        sea with waves ``wave`` (n, N, 3: the first-order wave motion; taken after the run,
        from each sample's time and heading) and, only when asked for, ``wave_xy`` (n, N, 2:
        its horizontal part alone, what ``evaluation.dp_metrics`` reads, at half the cost).
        ``record``: True for all, False for None, or the keys to keep (with ``t``).
        """
        n = int(round(duration / self.period))
        if not record:
            for _ in range(n):
                self.step()
            return None
        shapes = {'eta': (3,), 'nu': (3,), 'z1': (3,), 'tau': (3,),
                  'theta_hat': (max(g.controller.theta0.size for g in self.groups),)}
        if self.actuators is not None:
            shapes.update(thrust=(len(self.actuators.thrusters),), limited=())
        if self.sea is not None and self.sea.waves is not None:
            shapes['wave'] = (3,)
        keep = set(shapes) if record is True else set(record) & (set(shapes) | {'wave_xy'})
        waves = keep & {'wave', 'wave_xy'} if 'wave' in shapes else set()
        keep -= {'wave', 'wave_xy'}
        out = {'t': np.empty(n)}
        out.update({key: np.empty((n, self.n, *shapes[key]), bool if key == 'limited' else float)
                    for key in keep})
        if 'theta_hat' in out:
            out['theta_hat'].fill(np.nan)
        heading = np.empty((n, self.n)) if 'wave' in waves else None
        for k in range(n):
            t, eta, nu, ref, tau = self.step()
            out['t'][k] = t
            for key, value in (('eta', eta), ('nu', nu), ('tau', tau)):
                if key in out:
                    out[key][k] = value
            if 'z1' in out:
                if self.estimator is None:
                    for g in self.groups:
                        out['z1'][k, g.runs] = g.controller.last.z1
                else:  # the true error, not the law's (on the estimate)
                    out['z1'][k] = eta - ref[0]
                    out['z1'][k, :, 2] = wrap_angle(out['z1'][k, :, 2])
            if 'theta_hat' in out:
                for g in self.groups:
                    theta = g.controller.theta_hat
                    out['theta_hat'][k, g.runs, :theta.shape[1]] = theta
            if heading is not None:
                heading[k] = eta[:, 2]
            if 'thrust' in out:
                out['thrust'][k] = self.allocator.u
            if 'limited' in out:
                saturated = np.zeros(self.n, bool)
                for g in self.groups:
                    if g.supervisor is not None:
                        saturated[g.runs] = g.supervisor.saturated
                size = np.maximum(np.linalg.norm(tau, axis=1), 1e-9)
                out['limited'][k] = saturated | (
                    np.linalg.norm(tau - self.achieved, axis=1) > 1e-6 * size)
        if 'wave' in waves:
            out['wave'] = self.sea.wave_motion_series(out['t'], heading)
        elif waves:
            out['wave_xy'] = self.sea.wave_motion_series(out['t'])
        return out


class RunOfBatch:
    """Run ``j`` of :meth:`BatchLoop.run`'s record: its fields as a Trace has them."""

    def __init__(self, out, j):
        self.t = out['t']
        for name in ('eta', 'nu', 'z1', 'tau', 'theta_hat', 'thrust', 'limited', 'wave'):
            setattr(self, name, out[name][:, j] if name in out else None)
        if 'wave_xy' in out:  # (its yaw not taken)
            self.wave = out['wave_xy'][:, j]
