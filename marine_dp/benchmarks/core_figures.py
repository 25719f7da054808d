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
The core's speed figures.

The controller step, the offline loop, the sea, thrust allocation and the state estimator.
"""

import math
import statistics
import time

import numpy as np

from marine_dp.benchmarks.figures import verdict
from marine_dp.core.controller import LAW_PRESETS
from marine_dp.core.simulation import DOF, metrics, run_continuous, SampledLoop, Scenario


def controller_step_us(scenario, harmonics=(0, 5, 20, 50), steps=200, rounds=30):
    """
    Return ``{(h, supervised): microseconds of one controller step}`` for each of ``harmonics``.

    ``supervised``: the safety Supervisor's step (what ``dp_controller`` runs) instead of the
    bare AdaptiveController's.  Each figure is the best of ``rounds`` rounds of ``steps``
    steps from a reset; a round times every case once, one after the other, so a slow
    stretch of the machine falls on all of them alike and the cost per harmonic is taken
    between figures measured side by side (the best round: the step's own cost, the least
    disturbed by the rest of the machine).
    """
    cases = {}
    for h in harmonics:
        sc = Scenario({**scenario.sections,
                       'dp_controller': {**scenario.controller_params, 'harmonics': h}})
        cases[h, False], cases[h, True] = sc.controller(), sc.supervisor()
    refs = [scenario.reference(0.01 * k) for k in range(steps)]
    eta, nu = np.array([1.0, -1.0, 0.5]), np.array([0.1, 0.2, 0.01])
    best = dict.fromkeys(cases, math.inf)
    for _ in range(rounds):
        for key, ctl in cases.items():
            ctl.reset()
            t0 = time.perf_counter()
            for ref in refs:
                ctl.step(0.001, eta, nu, ref)
            best[key] = min(best[key], (time.perf_counter() - t0) / steps * 1e6)
    return best


def offline_run(scenario, duration):
    """Return (wall s, metrics) of the sampled loop at 1 kHz over ``duration``."""
    loop = SampledLoop(scenario, control_period=0.001)
    t0 = time.perf_counter()
    trace = loop.run(duration)
    return time.perf_counter() - t0, metrics(trace)


def solve_ivp_run(scenario, duration):
    """Return (wall s, metrics) of the continuous law through solve_ivp RK45, rtol 1e-8."""
    t0 = time.perf_counter()
    trace = run_continuous(scenario, duration=duration, dt=0.001, method='RK45', rtol=1e-8,
                           atol=1e-10)
    return time.perf_counter() - t0, metrics(trace)


def core_figures(figures, config, duration):
    """Print (and add) the core figures: controller, offline loop, sea, allocation, observer."""
    scenario = Scenario.from_file(config)

    print('Controller step (the best of 30 rounds of 200 steps, every case in each round; '
          'the law, then supervised as the node runs it)')
    step = controller_step_us(scenario)
    us = {h: v for (h, supervised), v in step.items() if not supervised}
    sup = {h: v for (h, supervised), v in step.items() if supervised}
    for h, v in us.items():
        print(f'  h = {h:2d}: {v:7.2f} us/step, supervised {sup[h]:7.2f} us/step '
              f'(ratio {sup[h] / v:.2f})')
        figures.add(f'controller_step.h{h}_us', v, 'us', target=10.0 if h == 5 else None)
        figures.add(f'controller_step.h{h}_supervised_us', sup[h], 'us', baseline=v)
    # Linear growth: the cost per harmonic from 20 to 50 is no steeper than from 5 to 20
    # (50 % slack for timer noise, 0.05 us absolute).
    slope_low, slope_high = (us[20] - us[5]) / 15.0, (us[50] - us[20]) / 30.0
    linear = slope_high <= 1.5 * slope_low + 0.05
    figures.add('controller_step.us_per_harmonic_5_to_20', slope_low, 'us')
    figures.add('controller_step.us_per_harmonic_20_to_50', slope_high, 'us',
                baseline=slope_low, note='linear in h: at most 1.5 x the baseline + 0.05 us')
    print(f'  target h = 5 <= 10 us: {verdict(us[5] <= 10.0)}; cost per harmonic '
          f'{slope_low:.3f} us (5->20), {slope_high:.3f} us (20->50): '
          f'{"linear" if linear else "steeper than linear"}')

    print(f"\nSection 5 run, h = 5, {duration:g} s, the paper's law (as solve_ivp integrates it)")
    paper = Scenario.from_file(config, {'dp_controller': LAW_PRESETS['paper']})
    wall, m = offline_run(paper, duration)
    base_wall, base_m = solve_ivp_run(paper, duration)
    rtf = duration / wall
    print(f'  sampled loop at 1 kHz (RK4 plant): {wall:7.2f} s wall, {rtf:6.1f}x real time')
    print(f'  baseline solve_ivp RK45 rtol 1e-8: {base_wall:7.2f} s wall, '
          f'{duration / base_wall:6.1f}x real time')
    print(f'  ratio baseline / sampled loop: {base_wall / wall:.2f}')
    worst = 0.0
    for d in DOF:
        r = m[d]['l2_z1'] / base_m[d]['l2_z1'] - 1.0
        worst = max(worst, abs(r))
        print(f'  L2 z1 {d:3s}: {m[d]["l2_z1"]:.5f} vs {base_m[d]["l2_z1"]:.5f} '
              f'({100 * r:+.3f} %)')
    print(f'  target >= 50x real time: {verdict(rtf >= 50.0)}; '
          f'L2 within 1 % of solve_ivp: {verdict(worst <= 0.01)}')
    figures.add('offline_1khz.realtime_factor', rtf, 'x real time', baseline=duration / base_wall,
                target=50.0, better='higher', note='baseline: solve_ivp RK45 rtol 1e-8')
    figures.add('offline_1khz.l2_z1_worst_relative_to_solve_ivp', worst, '1', target=0.01)
    sea_figures(figures, config, duration)
    allocation_figures(figures)
    observer_figures(figures, config)
    capability_figures(figures, config)


def sea_figures(figures, config, duration):
    """Print the cost of the environment: the offline step with and without the sea."""
    import os
    vessel = os.path.join(os.path.dirname(config), 'vessels', 'cybership2.yaml')
    common = {'integration_step': 0.001, 'step_period': 0.001}

    def wall(sim):
        from marine_dp.core.assembly import make_sensors
        sc = Scenario.from_file([config, vessel], {
            'vessel_sim': {**common, **sim}, 'trajectory': {'reference.type': 'setpoint'},
            'dp_controller': {'control_period': 0.001}})
        loop = SampledLoop(sc)
        sensors = make_sensors(sc.sim_params)  # sampled every step, as vessel_sim does
        plant = loop.plant
        t0 = time.perf_counter()
        for _ in range(int(round(duration / 5.0 / 0.001))):
            loop.step()
            if sensors is not None:
                sensors.sample(plant.t, plant.eta, plant.nu,
                               lambda: plant.sea.wave_motion(plant.t, plant.x[2]))
        return time.perf_counter() - t0
    runs = {'paper': [], 'hull': [], 'sea': []}
    for _ in range(3):  # interleaved, median of three: the same machine load for all
        runs['paper'].append(wall({'coriolis': False, 'quadratic_damping': [0.0, 0.0, 0.0]}))
        runs['hull'].append(wall({}))
        runs['sea'].append(wall({'environment.sea_state': 'moderate',
                                 'current.speed_sigma': 0.01, 'sensors.enabled': True,
                                 'sensors.gnss.rate': 5.0, 'sensors.gnss.sigma': 0.01,
                                 'sensors.gnss.bias_sigma': 0.01, 'sensors.compass.rate': 50.0,
                                 'sensors.compass.sigma': 0.001, 'sensors.gyro.enabled': True,
                                 'sensors.velocity.enabled': True}))
    med = {k: statistics.median(v) for k, v in runs.items()}
    print(f'\nThe sea (CyberShip II, 1 kHz plant and control, {duration / 5.0:g} s, median of 3)')
    print(f"  the paper's plant (M, D only):        {med['paper']:6.2f} s wall")
    print(f"  + Coriolis, quadratic damping (hull): {med['hull']:6.2f} s wall "
          f"(ratio {med['hull'] / med['paper']:.2f})")
    print(f"  + current, wind, waves, sensors:       {med['sea']:6.2f} s wall "
          f"(ratio to the hull alone {med['sea'] / med['hull']:.2f})")
    print(f"  target the sea <= 1.5 x without it: {verdict(med['sea'] <= 1.5 * med['hull'])}")
    figures.add('sea.wall_ratio_to_hull', med['sea'] / med['hull'], '1', target=1.5,
                note='baseline: the same run with the hull terms only')


def allocation_figures(figures, n=500):
    """Print the time of one thrust allocation, DAQP against scipy's SLSQP."""
    from marine_dp.core.allocation import Allocator, Thruster
    rad = math.radians(30.0)
    layout = [Thruster('bow1', 'tunnel', (30.0, 0.0), 0.5 * math.pi, 150e3, -150e3, 1e5, 0.0),
              Thruster('bow2', 'tunnel', (22.0, 0.0), 0.5 * math.pi, 150e3, -150e3, 1e5, 0.0),
              Thruster('aft_port', 'azimuth', (-33.0, -6.0), 0.0, 450e3, 0.0, 3e5, rad),
              Thruster('aft_stbd', 'azimuth', (-33.0, 6.0), 0.0, 450e3, 0.0, 3e5, rad)]
    rng = np.random.default_rng(0)
    taus = rng.normal(size=(n, 3)) * np.array([3e5, 2e5, 1e7])  # some beyond reach
    print('\nThrust allocation (2 tunnels + 2 azimuths, 10 Hz rate limits, '
          f'{n} random wrenches, some beyond reach)')
    us = {}
    for solver in ('daqp', 'slsqp'):
        alloc = Allocator(layout, 0.1, solver=solver)
        t0 = time.perf_counter()
        failed = sum(not alloc.allocate(tau).ok for tau in taus)
        us[solver] = (time.perf_counter() - t0) / n * 1e6
        print(f'  {solver:5s}: {us[solver]:8.1f} us per allocation, {failed} not solved')
    print(f"  ratio slsqp / daqp: {us['slsqp'] / us['daqp']:.1f}; target daqp <= 300 us: "
          f"{verdict(us['daqp'] <= 300.0)}")
    figures.add('allocation.daqp_us', us['daqp'], 'us', baseline=us['slsqp'], target=300.0,
                note='baseline: scipy SLSQP on the same programme')


def observer_figures(figures, config, steps=5000):
    """Print the time of one state-estimator step against a bare covariance propagation."""
    import os
    from marine_dp.core.assembly import estimator_from_params
    files = [config, os.path.join(os.path.dirname(config), 'vessels', 'supply_vessel.yaml')]
    sc = Scenario.from_file(files, {'state_estimator': {'control_period': 0.02,
                                                        'waves.sea_state': 'moderate'}})
    est = estimator_from_params(sc.sections['state_estimator'])
    rng = np.random.default_rng(1)
    # 50 Hz steps, a 10 Hz compass with gyro and a 1 Hz GNSS, as the tests' vessel.
    schedule = []
    for k in range(steps):
        pending = {'gnss': [], 'imu': [], 'velocity': []}
        if k % 50 == 0:
            pending['gnss'].append((k, (tuple(rng.normal(0.0, 0.5, 2)), (0.25, 0.25))))
        if k % 5 == 0:
            pending['imu'].append((k, (float(rng.normal(0.0, 0.002)), 4e-6, 0.0, 2.5e-7)))
        schedule.append(pending)
    tau = np.array([1e4, 2e4, 1e5])
    est.step(0, tau, schedule[0])
    t0 = time.perf_counter()
    for k in range(1, steps):
        est.step(k * 20_000_000, tau, schedule[k])
    mean = (time.perf_counter() - t0) / (steps - 1) * 1e6
    full = {'gnss': schedule[0]['gnss'], 'imu': schedule[0]['imu'], 'velocity': []}
    t0 = time.perf_counter()
    for k in range(steps, steps + 1000):
        est.step(k * 20_000_000, tau, full)
    worst = (time.perf_counter() - t0) / 1000 * 1e6
    F, P = np.eye(15), est.observer.P.copy()
    t0 = time.perf_counter()
    for _ in range(steps):
        P = F @ P @ F.T
    floor = (time.perf_counter() - t0) / steps * 1e6
    print('\nState estimator (EKF, 15 states; 50 Hz steps, compass + gyro 10 Hz, GNSS 1 Hz)')
    print(f'  mean step: {mean:6.1f} us; a step with every sensor at once: {worst:6.1f} us')
    print(f'  baseline F P F^T alone (numpy, 15 x 15): {floor:5.1f} us; ratio {mean / floor:.1f}')
    print(f'  target mean step <= 50 us: {verdict(mean <= 50.0)}')
    figures.add('observer.mean_step_us', mean, 'us', baseline=floor, target=50.0,
                note='baseline: F P F^T alone')
    figures.add('observer.all_sensors_step_us', worst, 'us', baseline=floor)


def capability_figures(figures, config):
    """Print the DP capability Level 1 of the supply vessel against an LP bisection."""
    import os
    from marine_dp.cli.capability import analyse
    from marine_dp.core.capability import utilisation
    vessel = os.path.join(os.path.dirname(config), 'vessels', 'supply_vessel.yaml')
    t0 = time.perf_counter()
    result = analyse([vessel], 10.0)
    wall = time.perf_counter() - t0
    # The baseline: the obvious search, a bisection of the wind speed to 1e-3 m/s per
    # direction and case, each step the allocation's linear programme (the same LP).
    from marine_dp.cli.capability import loads_from_params
    from marine_dp.config.files import load_params_file
    from marine_dp.config.schema import validate
    from marine_dp.core.assembly import layout_from_params
    p = validate('vessel_sim', load_params_file(vessel)['vessel_sim'])
    thrusters, loads = layout_from_params(p), loads_from_params(p)
    t0 = time.perf_counter()
    worst = 0.0
    for case in result['cases'].values():
        for row in case['directions']:
            beta = math.radians(row['direction_deg'])
            lo, hi = 0.0, float(loads.V[-1])

            def held(v):
                t, _ = utilisation(thrusters, -loads(v, beta), case['failed'])
                return t is not None and t <= 1.0
            if held(hi):
                lo = hi
            while hi - lo > 1e-3:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if held(mid) else (lo, mid)
            worst = max(worst, abs(lo - row['limit_wind_speed']))
    base = time.perf_counter() - t0
    n = sum(len(c['directions']) for c in result['cases'].values())
    print(f'\nDP capability Level 1 (supply vessel, 36 directions x {len(result["cases"])} '
          f'cases: intact and each single failure)')
    print(f'  facets and roots: {wall:6.2f} s; baseline LP bisection to 1e-3 m/s: {base:6.2f} s '
          f'(ratio {base / wall:.1f}); largest difference {worst:.2g} m/s')
    print(f'  target <= 10 s: {verdict(wall <= 10.0)}')
    figures.add('capability.level1_wall_s', wall, 's', baseline=base, target=10.0,
                note=f'{n} limits; baseline: bisection by the allocation LP to 1e-3 m/s')
    figures.add('capability.level1_difference_to_bisection', worst, 'm/s')
