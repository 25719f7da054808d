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
DP trials: the metrics of a run, seeded variations of a scenario, and their statistics.

ROS-free.  :func:`dp_metrics` scores one offline run (a :class:`~marine_dp.core.simulation
.Trace`); :func:`seeded_sections` makes run ``i`` of a scenario (its environment seed and a
seeded offset of the initial pose); :func:`summary` gives mean, standard deviation and a
95 % interval of a metric over the runs; the suite of scenarios and controllers is
``config/scenarios/suite.yaml`` (:func:`load_suite`).
"""

import math
import os

import numpy as np

from marine_dp.core.errors import ConfigError, NotInBatch
from marine_dp.core.simulation import DOF, metrics

#: Per DOF, the band a settled error stays within (m, m, rad).
SETTLE_BAND = (0.5, 0.5, math.radians(2.0))


def settling_time(t, z1, since, band):
    """
    Return the time after ``since`` (s) from which ``|z1|`` stays within ``band``, or NaN.

    ``t`` (n,), ``z1`` (n,): one DOF's error.  NaN if it is outside the band at the end.
    """
    after = t >= since
    if not after.any():
        return float('nan')
    outside = np.nonzero(after & (np.abs(z1) > band))[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == t.size - 1:
        return float('nan')
    return float(t[last + 1] - since)


def dp_metrics(trace, step_time=0.0, band=SETTLE_BAND, score_from=0.0):
    """
    Return the DP metrics of a run as a flat ``{name: value}`` dict.

    Every metric but the settling time is over the samples from ``score_from`` (s) on
    (station keeping leaves its start-up transient out); the settling time looks at the
    whole run after ``step_time``.

    Per DOF (``_x``, ``_y``, ``_psi``): ``iae`` (integral of |z1|, m s or rad s),
    ``max_excursion`` (max |z1|), ``settling_time`` (s after ``step_time``, the last
    change of the setpoint, until |z1| stays within ``band``; NaN if it does not) and the
    paper's ``max_z1``, ``l2_z1``, ``l2_tau``.  Overall: ``footprint_p95`` (the 95th
    percentile of the horizontal position error, m), and on thrusters ``thrust_energy``
    (sum over thrusters of |T|^1.5 dt, N^1.5 s: proportional to the power of a propeller at
    its bollard point), ``wear`` (sum of |dT|, N) and ``saturated_share`` (share of
    samples the command was clipped or beyond the thrusters); without thrusters these
    three are NaN.  In a sea with waves, ``wave_floor_p95`` (the 95th percentile of the
    horizontal first-order wave motion alone, m: the part no DP controller may remove) and
    ``footprint_total_p95`` (of the error with the wave motion on top, m: where a point at
    the origin of the hull is); without waves both NaN.
    """
    t_all, z1_all = trace.t, trace.z1
    dt = float(np.median(np.diff(t_all))) if t_all.size > 1 else 0.0
    keep = t_all >= score_from
    if not keep.any():
        raise ConfigError('score_from', f'{score_from} s is after the run ({t_all[-1]} s)')
    part = _Part(trace, keep)
    z1 = part.z1
    out = {}
    paper = metrics(part)
    for i, d in enumerate(DOF):
        e = np.abs(z1[:, i])
        out[f'iae_{d}'] = float(e.sum() * dt)
        out[f'max_excursion_{d}'] = float(e.max())
        out[f'settling_time_{d}'] = settling_time(t_all, z1_all[:, i], step_time, band[i])
        for key in ('max_z1', 'l2_z1', 'l2_tau'):
            out[f'{key}_{d}'] = paper[d][key]
    out['footprint_p95'] = float(np.percentile(np.hypot(z1[:, 0], z1[:, 1]), 95.0))
    if part.wave is not None:
        w = part.wave
        out['wave_floor_p95'] = float(np.percentile(np.hypot(w[:, 0], w[:, 1]), 95.0))
        out['footprint_total_p95'] = float(np.percentile(
            np.hypot(z1[:, 0] + w[:, 0], z1[:, 1] + w[:, 1]), 95.0))
    else:
        out['wave_floor_p95'] = out['footprint_total_p95'] = float('nan')
    if part.thrust is not None:
        T = part.thrust
        out['thrust_energy'] = float((np.abs(T) ** 1.5).sum() * dt)
        out['wear'] = float(np.abs(np.diff(T, axis=0)).sum())
        out['saturated_share'] = float(np.mean(part.limited))
    else:
        out['thrust_energy'] = out['wear'] = out['saturated_share'] = float('nan')
    return out


class _Part:
    """The samples ``keep`` of a trace (the fields dp_metrics reads)."""

    def __init__(self, trace, keep):
        self.t, self.z1, self.tau = trace.t[keep], trace.z1[keep], trace.tau[keep]
        self.thrust = None if trace.thrust is None else trace.thrust[keep]
        self.limited = None if trace.limited is None else trace.limited[keep]
        self.wave = None if trace.wave is None else trace.wave[keep]


def summary(values):
    """
    Return ``{'n', 'mean', 'std', 'ci95'}`` of a metric over runs (NaNs left out).

    ``ci95`` is the half-width of the 95 % interval of the mean (Student's t with n - 1
    degrees of freedom); n < 2 gives NaN.
    """
    from scipy.stats import t as student
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    n = int(v.size)
    if n == 0:
        return {'n': 0, 'mean': float('nan'), 'std': float('nan'), 'ci95': float('nan')}
    std = float(v.std(ddof=1)) if n > 1 else float('nan')
    ci = float(student.ppf(0.975, n - 1) * std / math.sqrt(n)) if n > 1 else float('nan')
    return {'n': n, 'mean': float(v.mean()), 'std': std, 'ci95': ci}


def seeded_sections(sections, seed, pose_sigma=(0.0, 0.0, 0.0)):
    """
    Return a copy of ``{node: overrides}`` for run ``seed``.

    ``vessel_sim``'s ``environment.seed`` is ``seed`` (the wave phases, the gusts, the
    current and the sensor noise all draw from it) and ``initial_eta`` is moved by a
    normal offset of ``pose_sigma`` (m, m, rad) drawn from the seed.
    """
    out = {node: dict(values) for node, values in sections.items()}
    sim = out.setdefault('vessel_sim', {})
    sim['environment.seed'] = int(seed)
    if any(s > 0.0 for s in pose_sigma):
        rng = np.random.default_rng([int(seed), 7])
        base = np.array(sim.get('initial_eta', [0.0, 0.0, 0.0]), float)
        sim['initial_eta'] = (base + rng.normal(0.0, 1.0, 3) * np.array(pose_sigma)).tolist()
    return out


def suite_file():
    """Return the path of the installed (or source-tree) config/scenarios/suite.yaml."""
    from marine_dp.config.files import default_config
    return os.path.join(os.path.dirname(default_config()), 'scenarios', 'suite.yaml')


def load_suite(path=None):
    """
    Read a suite file (default: the installed config/scenarios/suite.yaml).

    Returns ``{scenario: {files, overrides, duration, step_time, score_from, pose_sigma,
    description, controllers: {name: {files, overrides, nominal_model}}}}``, the files'
    paths made absolute (they are relative to config/).

    Raises
    ------
    ConfigError
        Naming the scenario and the key that is missing or wrong.

    """
    import yaml
    path = path or suite_file()
    root = os.path.dirname(os.path.dirname(os.path.abspath(path)))
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    out = {}
    for name, sc in (doc.get('scenarios') or {}).items():
        for key in ('files', 'duration', 'controllers'):
            if key not in sc:
                raise ConfigError(f'{name}.{key}', f'missing in {path}')
        controllers = {}
        for cname, c in sc['controllers'].items():
            c = c or {}
            controllers[cname] = {'files': [os.path.join(root, f) for f in c.get('files', [])],
                                  'overrides': c.get('overrides', {}) or {},
                                  'nominal_model': c.get('nominal_model', '')}
        out[name] = {'files': [os.path.join(root, f) for f in sc['files']],
                     'overrides': sc.get('overrides', {}) or {},
                     'duration': float(sc['duration']),
                     'step_time': float(sc.get('step_time', 0.0)),
                     'score_from': float(sc.get('score_from', 0.0)),
                     'pose_sigma': tuple(float(v) for v in sc.get('pose_sigma', (0, 0, 0))),
                     'controllers': controllers,
                     'description': sc.get('description', '')}
    return out


def merged_overrides(*layers):
    """Merge ``{node: {parameter: value}}`` layers, later ones winning per parameter."""
    out = {}
    for layer in layers:
        for node, values in (layer or {}).items():
            out.setdefault(node, {}).update(values or {})
    return out


def trial_scenario(scenario, controller, seed):
    """Return the Scenario of run ``seed`` of ``scenario`` (a suite entry) with ``controller``."""
    from marine_dp.core.simulation import Scenario
    files = scenario['files'] + controller['files']
    sections = seeded_sections(merged_overrides(scenario['overrides'], controller['overrides']),
                               seed, scenario['pose_sigma'])
    sc = Scenario.from_file(files, sections)
    if controller.get('nominal_model') == 'vessel':
        from marine_dp.core.baselines import theta_of_model
        p = sc.sim_params
        theta = theta_of_model(p['mass_matrix'], p['damping_matrix'])
        sc = Scenario.from_file(files, merged_overrides(sections,
                                                        {'dp_controller': {'theta0': theta}}))
    elif controller.get('nominal_model'):
        raise ConfigError('nominal_model', f"{controller['nominal_model']!r} is not 'vessel'")
    return sc


#: What :func:`dp_metrics` reads of a batch's record (:meth:`~marine_dp.core.batch.
#: BatchLoop.run` keeps only these: half the memory of the whole record; of the wave
#: motion its horizontal part).
METRIC_RECORDS = ('z1', 'tau', 'thrust', 'limited', 'wave_xy')


def run_trials(trials, duration=None, track_every=0, engine='batch'):
    """
    Run ``trials`` offline, each ``(scenario, controller, seed)``; return ``(rows, note)``.

    ``rows``: one ``(metrics, track)`` per trial, in order, as :func:`run_trial` gives them
    (``track`` of seed 0 only, None for the others).  ``duration`` None: each scenario's.
    ``engine`` ``'batch'`` steps the trials together (:class:`~marine_dp.core.batch.
    BatchLoop`, supervised: each run equals its single run to rounding), which needs one
    duration and scenarios of one :func:`~marine_dp.core.batch.batch_key` (the seeds of
    one pair, or of pairs that differ only in their sea, GNSS, failure or controller); a
    configuration the batch engine does not run (:class:`~marine_dp.core.errors.
    NotInBatch`) and ``'single'`` run them one at a time.  ``note`` is None, the
    NotInBatch that sent the trials to the single engine, or what the batch says of how it
    ran them (:attr:`~marine_dp.core.batch.BatchLoop.note`: an azimuth layout's allocation,
    run by run).
    """
    trials = list(trials)
    durations = [sc['duration'] if duration is None else duration for sc, _, _ in trials]
    if engine not in ('batch', 'single'):
        raise ConfigError('--engine', f"{engine!r} is not 'batch' or 'single'")
    fallback = None
    if engine == 'batch':
        from marine_dp.core.batch import BatchLoop, RunOfBatch
        scs = [trial_scenario(scenario, controller, seed) for scenario, controller, seed in trials]
        try:
            if len(set(durations)) > 1:
                raise NotInBatch('duration', 'differs between the runs of a batch')
            loop = BatchLoop(scs, supervised=True)
        except NotInBatch as exc:
            fallback = exc
        else:
            out = loop.run(durations[0], record=METRIC_RECORDS)
            rows = []
            for j, (scenario, _, seed) in enumerate(trials):
                run = RunOfBatch(out, j)
                track = (run.z1[::track_every, :2].tolist()
                         if track_every and seed == 0 else None)
                rows.append((dp_metrics(run, scenario['step_time'],
                                        score_from=scenario['score_from']), track))
            return rows, loop.note
    rows = [run_trial(scenario, controller, seed, d, track_every if seed == 0 else 0)
            for (scenario, controller, seed), d in zip(trials, durations)]
    return rows, fallback


def run_trial(scenario, controller, seed, duration=None, track_every=0):
    """
    Run one trial offline; return ``(metrics, track)``.

    ``track``: every ``track_every``-th sample's horizontal error ``[z1_x, z1_y]`` (for the
    footprint plot), or None.
    """
    from marine_dp.core.simulation import SampledLoop
    sc = trial_scenario(scenario, controller, seed)
    trace = SampledLoop(sc).run(scenario['duration'] if duration is None else duration)
    track = trace.z1[::track_every, :2].tolist() if track_every else None
    return dp_metrics(trace, scenario['step_time'], score_from=scenario['score_from']), track
