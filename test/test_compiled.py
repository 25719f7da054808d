"""The batch's compiled plant step (core/compiled.py): each run is its single run, to the bit."""

import os

from hypothesis import given, settings, strategies as st
from marine_dp.config.files import load_params_file
from marine_dp.config.schema import validate
from marine_dp.core import model
from marine_dp.core.compiled import plant_step_runs
from marine_dp.core.model import HullTerms, VesselParameters
import numpy as np

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')


def vessel(name):
    p = validate('vessel_sim', load_params_file(
        os.path.join(CONFIG, 'vessels', name + '.yaml'))['vessel_sim'])
    return p, VesselParameters(p['mass_matrix'], p['damping_matrix'])


SUPPLY, PARAMS = vessel('supply_vessel')  # quadratic damping, no Coriolis terms
CS2, CS2_PARAMS = vessel('cybership2')    # Coriolis terms
CS2_HULL = HullTerms(CS2_PARAMS, CS2['rigid_body'], (2.0, 7.0, 0.3))
#: Each case's vessel and hull constants.
HULLS = {
    'none': (PARAMS, model.NO_HULL),
    'quadratic': (PARAMS, HullTerms(PARAMS, None, SUPPLY['quadratic_damping']).constants),
    'coriolis': (CS2_PARAMS, CS2_HULL.constants),
}


def floats(bound):
    return st.floats(-bound, bound, allow_nan=False, allow_infinity=False)


def run(n, bounds):
    return st.tuples(*(st.lists(floats(b), min_size=n, max_size=n) for b in bounds))


@st.composite
def batches(draw):
    n = draw(st.integers(1, 6))
    x = draw(run(n, (500.0, 500.0, 10.0, 8.0, 4.0, 0.2)))
    tau = draw(run(n, (3e6, 3e6, 1e8)))
    d = [draw(run(n, (1e6, 1e6, 3e7))) for _ in range(3)]
    env = draw(run(n, (2.0, 2.0, 1e6, 1e6, 3e7)))
    return (np.array(x), np.array(tau), np.array(d), np.array(env),
            draw(st.sampled_from(sorted(HULLS))), draw(st.floats(1e-3, 0.5)))


@settings(max_examples=150, deadline=None)
@given(batches())
def test_every_run_of_the_compiled_step_is_the_single_runs_rk4_step_to_the_bit(batch):
    x, tau, d, env, case, h = batch
    params, hull = HULLS[case]
    copies = [a.copy() for a in (x, tau, d, env)]
    held = None if case == 'none' else (hull, env)
    out = plant_step_runs(x, tau, d, h, params, held)
    for j in range(x.shape[1]):
        alone = model._plant_step(
            tuple(x[:, j]), tuple(tau[:, j]), *(tuple(d[k, :, j]) for k in range(3)), h,
            params.M_inv_rows, params.M_inv_D_rows, hull,
            model.NO_ENV if held is None else tuple(env[:, j]))
        np.testing.assert_array_equal(out[:, j], alone)
    for a, b in zip((x, tau, d, env), copies):
        np.testing.assert_array_equal(a, b)  # the inputs are left alone


def test_the_sea_moves_the_step():
    # The hull terms and the held environment are in the compiled step, not dropped: the
    # same run with and without them ends apart, and the first stage's rates are the
    # plant's with the hull's wrench minus the held tau_env added to d.
    x = np.array([[0.0], [0.0], [0.3], [1.0], [0.5], [0.01]])
    tau, d = np.zeros((3, 1)), np.zeros((3, 3, 1))
    env = np.array([[0.5], [-0.3], [20.0], [-10.0], [3.0]])
    bare = plant_step_runs(x, tau, d, 0.1, CS2_PARAMS, None)
    sea = plant_step_runs(x, tau, d, 0.1, CS2_PARAMS, (CS2_HULL.constants, env))
    assert np.abs(sea - bare)[3:].min() > 1e-6
    state = tuple(x[:, 0])
    e = CS2_HULL.wrench(state, (0.5, -0.3))
    rates = model._plant_rhs(state, (0.0, 0.0, 0.0), (e[0] - 20.0, e[1] + 10.0, e[2] - 3.0),
                             CS2_PARAMS.M_inv_rows, CS2_PARAMS.M_inv_D_rows)
    first = model._plant_stage(state, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                               CS2_PARAMS.M_inv_rows, CS2_PARAMS.M_inv_D_rows,
                               CS2_HULL.constants, tuple(env[:, 0]))
    np.testing.assert_array_equal(first, rates)
    assert min(abs(v) for v in e) > 1e-3  # the hull's wrench is there to be added
