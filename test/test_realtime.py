"""The paper's scenario in real time, one process per node, for two minutes (slow)."""

import os

import pytest

from marine_dp.cli import realtime_run

from conftest import CONFIG, ros_domain

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_two_minutes_realtime_at_100_hz_stay_bounded_and_equal_offline_with_their_timing(tmp_path):
    # What the README's realtime commands do: four processes (recorder, trajectory,
    # dp_controller, vessel_sim), 100 Hz, the simulator's /clock as the one time base.
    env = {**os.environ, 'ROS_DOMAIN_ID': ros_domain(4)}
    bag, results = realtime_run.run(CONFIG, 100.0, 120.0, 'default',
                                    str(tmp_path / 'rt'), env=env, log=lambda *_: None)
    for module, (code, lines) in results.items():
        assert code == 0, (module, lines[-10:])  # SIGINT: a clean exit
    s = realtime_run.analyse(bag, CONFIG, 100.0)
    assert s['simulated_s'] >= 119.9 and s['answered'] == s['steps']
    # Bounded over the whole run: after the start-up transient every 10 s window stays
    # below 1 cm / 0.01 rad, the last one included (the runs had diverged by now).
    assert all(err < 0.01 for start, err in s['windows'] if start >= 10.0), s['windows']
    # The first 50 s are the offline loop's with this run's timing replayed: the steps the
    # simulator integrated with an older wrench (late) and those the controller ran on an
    # extrapolated reference, as their /diagnostics name them. A late wrench in the first
    # second's transient moves the L2 of tau by percent (seen: 4 % on y from 3 late
    # wrenches), so the plain lockstep metrics are reported, not compared.
    rp = s['replay_first_50_s']
    assert rp['steps_compared'] == 5000
    assert rp['max_tau_difference'] <= 1e-9 * rp['tau_scale'], (rp, s['held_steps'])
    assert rp['max_eta_difference'] <= 1e-9, (rp, s['extrapolated_steps'])
    # Every late step and extrapolated reference of the compared 50 s is named, so replayed
    # (each report names those since the one before, so none is left out on a busy machine).
    assert s['events_whole_through'] >= rp['steps_compared'] - 1, s['events_whole_through']
    assert s['diagnostic_levels']['dp_controller']['ERROR'] == 0
    # How many wrenches came late is a timing figure (it grows with the machine's load): the
    # benchmark measures it against its 1 % target (realtime.late_wrench_share); here every
    # late one is replayed.
    print(f"late wrenches: {s['late_wrenches']} of {s['steps']} steps; real-time factor "
          f"{s['real_time_factor']}")
    assert 0.9 < s['real_time_factor'] < 1.1
