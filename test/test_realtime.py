"""The paper's scenario in real time, one process per node, for two minutes (slow)."""

import os

import pytest

from marine_dp.cli import realtime_run

from conftest import CONFIG

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_two_minutes_realtime_at_100_hz_stay_bounded_and_match_lockstep(tmp_path):
    # What the README's realtime commands do: four processes (recorder, trajectory,
    # dp_controller, vessel_sim), 100 Hz, the simulator's /clock as the one time base.
    env = {**os.environ, 'ROS_DOMAIN_ID': str(100 + os.getpid() % 100)}
    bag, results = realtime_run.run(CONFIG, 100.0, 120.0, 'default',
                                    str(tmp_path / 'rt'), env=env, log=lambda *_: None)
    for module, (code, lines) in results.items():
        assert code == 0, (module, lines[-10:])  # SIGINT: a clean exit
    s = realtime_run.analyse(bag, CONFIG, 100.0)
    assert s['simulated_s'] >= 119.9 and s['answered'] == s['steps']
    # Bounded over the whole run: after the start-up transient every 10 s window stays
    # below 1 cm / 0.01 rad, the last one included (the runs had diverged by now).
    assert all(err < 0.01 for start, err in s['windows'] if start >= 10.0), s['windows']
    # The first 50 s give the lockstep (offline) loop's metrics: each state's reference is
    # there before it, so only a late wrench (a few in 12000) can make a difference.
    for dof, m in s['first_50_s'].items():
        assert abs(m['rel_l2_z1']) < 0.01, (dof, m, s['late_wrenches'])
        assert abs(m['rel_l2_tau']) < 0.03, (dof, m, s['late_wrenches'])
    assert s['diagnostic_levels']['dp_controller']['ERROR'] == 0
    assert s['late_wrenches'] < 0.01 * s['steps']
    assert 0.9 < s['real_time_factor'] < 1.1
