"""Thrust allocation for a batch of runs: each run's command equals its per-run allocator's."""

import os

from marine_dp.config.files import load_params_file
from marine_dp.config.schema import validate
from marine_dp.core.allocation import fixed_window
from marine_dp.core.assembly import allocator_from_params, layout_from_params
from marine_dp.core.batch_allocation import BatchAllocator, reachable
from marine_dp.core.errors import ConfigError
import numpy as np
import pytest

VESSELS = os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels')


def allocator_params(*files, **changes):
    values = {}
    for name in files:
        values.update(load_params_file(os.path.join(VESSELS, name))['thrust_allocator'])
    return validate('thrust_allocator', {**values, **changes})


def compare(p, runs, steps, scales, seed):
    """Return the largest |u_batch - u_run| / f_max and the share that needed the slack."""
    thrusters = layout_from_params(p)
    singles = [allocator_from_params(thrusters, p) for _ in range(runs)]
    batch = BatchAllocator(allocator_from_params(thrusters, p), runs)
    reach = np.abs(singles[0].B) @ singles[0].f_max
    rng = np.random.default_rng(seed)
    worst, slack = 0.0, 0
    tau = np.zeros((runs, 3))
    for _ in range(steps):
        # A slowly moving wrench per run (as a DP controller's), now and then a jump.
        tau = 0.9 * tau + 0.1 * rng.uniform(-1.0, 1.0, (runs, 3)) * reach * rng.choice(
            scales, (runs, 1))
        jump = rng.random(runs) < 0.05
        tau[jump] = rng.uniform(-1.0, 1.0, (jump.sum(), 3)) * reach * rng.choice(scales)
        u, achieved = batch.allocate(tau)
        single = [a.allocate(tau[i]) for i, a in enumerate(singles)]
        assert all(s.ok for s in single)
        want = np.array([s.u for s in single])
        worst = max(worst, float(np.max(np.abs(u - want) / singles[0].f_max)))
        np.testing.assert_allclose(achieved, u @ singles[0].B.T)
        slack += int(batch.slack.sum())
    return worst, slack / (runs * steps)


@pytest.mark.parametrize('files', [('supply_vessel.yaml',),
                                   ('supply_vessel.yaml', 'supply_vessel_2022_layout.yaml'),
                                   ('cybership2.yaml',)],
                         ids=['supply', 'supply_2022', 'cybership2'])
@pytest.mark.parametrize('seed', [0, 1])
def test_each_run_of_a_batch_is_allocated_as_its_own_allocator_allocates_it(files, seed):
    worst, slack = compare(allocator_params(*files), runs=40, steps=60,
                           scales=[0.05, 0.3, 1.5], seed=seed)
    assert worst < 1e-9
    assert 0.0 < slack < 1.0  # both programmes were solved: tau met exactly, and the slack


def test_an_unavailable_thruster_stays_at_zero_in_every_run():
    p = allocator_params('supply_vessel.yaml', **{'allocation.unavailable': ['bow_1']})
    worst, _ = compare(p, runs=20, steps=40, scales=[0.05, 0.5], seed=3)
    assert worst < 1e-9


def test_a_thruster_failed_in_some_runs_is_zero_there_only():
    p = allocator_params('supply_vessel.yaml')
    thrusters = layout_from_params(p)
    batch = BatchAllocator(allocator_from_params(thrusters, p), 4)
    single = allocator_from_params(thrusters, p)
    single.fail('bow_1')
    batch.fail('bow_1', [1, 3])
    tau = np.tile([2e4, 5e4, 1e6], (4, 1))
    u, _ = batch.allocate(tau)
    assert np.all(u[[1, 3], 0] == 0.0) and np.all(u[[0, 2], 0] != 0.0)
    np.testing.assert_allclose(u[1], single.allocate(tau[1]).u, rtol=0, atol=1e-9 * 2e5)


def test_an_azimuth_layout_is_refused_naming_the_parameter():
    p = allocator_params('supply_vessel.yaml', 'supply_vessel_azimuth.yaml')
    with pytest.raises(ConfigError, match='azimuth') as info:
        BatchAllocator(allocator_from_params(layout_from_params(p), p), 3)
    assert info.value.name == 'thrusters.kinds'


def test_reachability_is_the_box_image_of_the_thrust_window():
    # A wrench is reachable exactly when the exact programme has a solution: sampled points
    # of the box map to reachable wrenches, and past the zonotope's support they are not.
    p = allocator_params('supply_vessel.yaml')
    batch = BatchAllocator(allocator_from_params(layout_from_params(p), p), 500)
    rng = np.random.default_rng(5)
    lo, hi = fixed_window(rng.uniform(-0.5, 0.5, (500, 6)), batch.f_min, batch.step)
    inside = (lo + rng.random((500, 6)) * (hi - lo)) @ batch.E.T
    assert reachable(batch.E, batch.normals, inside, lo, hi).all()
    # Along d the box's image reaches d^T c + sum_j r_j |d^T e_j| (its support): 1 % past it
    # along d is outside.
    d = rng.normal(size=(500, 3))
    support = np.sum(np.abs(d @ batch.E) * 0.5 * (hi - lo), axis=1)
    past = 0.5 * (lo + hi) @ batch.E.T + d * (1.01 * support / np.sum(d * d, axis=1))[:, None]
    assert not reachable(batch.E, batch.normals, past, lo, hi).any()
