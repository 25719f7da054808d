"""
The adaptive law on saturating thrusters: the windup, and the anti-windup that holds it.

The paper's vessel on a made-up layout (two tunnels, two main propellers; not the paper's:
it has none), 60 s of eq. (48) at 100 Hz through allocation and thruster dynamics.
"""

from marine_dp.core.simulation import SampledLoop, Scenario
import numpy as np
import pytest


def layout(f_max):
    return {'thrusters.names': ['bow', 'stern', 'main_port', 'main_stbd'],
            'thrusters.kinds': ['tunnel', 'tunnel', 'main', 'main'],
            'thrusters.x': [0.5, -0.5, -0.5, -0.5], 'thrusters.y': [0.0, 0.0, -0.3, 0.3],
            'thrusters.alpha': [1.5707963267948966, 1.5707963267948966, 0.0, 0.0],
            'thrusters.f_max': [f_max] * 4, 'thrusters.f_min': [-f_max] * 4,
            'thrusters.rate': [1e6] * 4, 'thrusters.azimuth_rate': [0.0] * 4,
            'thrusters.time_constant': [0.005] * 4}


def run(paper_config, f_max, anti_windup):
    sc = Scenario.from_file(paper_config, {
        'vessel_sim': {**layout(f_max), 'input': 'thrusters', 'step_period': 0.01},
        'dp_controller': {'control_period': 0.01,
                          'actuation_feedback': True,
                          'safety.anti_windup_threshold': anti_windup}})
    loop = SampledLoop(sc)
    theta, short, z1 = [], [], []
    for _ in range(6000):
        _, _, _, _, tau = loop.step()
        theta.append(np.abs(loop.controller.theta_hat).max())
        short.append(np.linalg.norm(tau - loop.achieved) > 0.05 * np.linalg.norm(tau))
        z1.append(np.abs(loop.controller.last.z1).max())
    return np.array(theta), np.array(short), np.array(z1), loop.supervisor


@pytest.mark.slow
def test_saturation_winds_the_estimates_up_and_the_anti_windup_holds_them(paper_config):
    free, free_short, free_z1, _ = run(paper_config, 1e6, 0.0)
    wound, short, z1, _ = run(paper_config, 120.0, 0.0)
    held, held_short, held_z1, sup = run(paper_config, 120.0, 0.05)
    assert not free_short.any() and short.sum() > 20  # the 120 N layout saturates
    # Windup: the estimates go further while the thrusters fall short than unsaturated.
    assert wound.max() > 1.2 * free.max()
    # The anti-windup (estimates held on samples after a short-fallen command) keeps them
    # below the unsaturated excursion, and the vessel tracks as well afterwards.
    assert held.max() < 0.6 * wound.max() and held.max() < free.max()
    assert sup.counts['actuator_limited'] == held_short.sum()
    for trace in (z1, held_z1):
        assert trace[-1000:].max() < 0.01  # the last 10 s within 1 cm
