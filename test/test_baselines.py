"""The baselines beside the paper's law: fixed backstepping and the nonlinear PID."""

from hypothesis import given, settings, strategies as st
from marine_dp.core.errors import ConfigError, NonFiniteInput
from marine_dp.core.assembly import make_supervisor
from marine_dp.core.simulation import SampledLoop, Scenario
import numpy as np
import pytest

from conftest import CONFIG, CONTROLLERS


def scenario(kind, **more):
    return Scenario.from_file(CONFIG, {'dp_controller': {**CONTROLLERS[kind], **more}})


@pytest.mark.parametrize('kind', ['backstepping', 'pid', 'du2018'])
def test_each_baseline_tracks_eq_48(kind):
    # 20 s of Section 5 at 1 kHz: the error falls from its 1 m start to within 10 cm.
    trace = SampledLoop(scenario(kind)).run(20.0)
    assert np.abs(trace.z1[-2000:, :2]).max() < 0.1
    assert np.all(np.isfinite(trace.tau))


@pytest.mark.parametrize('changes, key', [
    ({'controller.type': 'pid'}, 'pid.kp'),  # no gains given: zero, refused
    ({'controller.type': 'pid', 'pid.kp': [1.0, 1.0, 1.0]}, 'pid.kd'),
    ({'controller.type': 'backstepping'}, 'harmonics'),  # paper.yaml's h = 5
    ({'controller.type': 'lqr'}, 'controller.type'),
    ({'controller.type': 'du2018', 'du2018.g': [1.0] * 12}, 'du2018.g'),  # not Hurwitz
    ({'controller.type': 'du2018', 'du2018.g': [-1.0] * 12}, 'du2018.g'),  # not controllable
    ({'controller.type': 'du2018', 'du2018.l': [2.0] * 36}, 'du2018.l'),  # not per DOF
    ({'controller.type': 'du2018', 'du2018.q_kappa': [0.0] * 3}, 'du2018.q_kappa'),
    ({'controller.type': 'du2018', 'du2018.k1': [0.0] * 3}, 'du2018.k1'),
])
def test_bad_controller_parameters_are_refused_naming_the_key(changes, key):
    with pytest.raises(ConfigError) as info:
        Scenario.from_file(CONFIG, {'dp_controller': changes}).controller()
    assert info.value.name == key


def test_the_pid_integral_stops_when_held_and_stays_within_its_limit():
    sc = scenario('pid', **{'pid.integral_limit': [0.5, 0.5, 0.5]})
    pid = sc.controller()
    ref = (np.zeros(3), np.zeros(3), np.zeros(3))
    eta = np.array([2.0, -2.0, 0.5])
    pid.step(0.1, eta, np.zeros(3), ref)
    np.testing.assert_allclose(pid.xi, 0.1 * eta)
    pid.step(0.1, eta, np.zeros(3), ref, adapt=False)  # the supervisor holds it
    np.testing.assert_allclose(pid.xi, 0.1 * eta)
    for _ in range(100):
        pid.step(0.1, eta, np.zeros(3), ref)
    np.testing.assert_allclose(pid.xi, [0.5, -0.5, 0.5])


PID_INPUTS = ('eta', 'nu', 'eta_d', 'eta_d_dot', 'eta_d_ddot')


@settings(max_examples=40, deadline=None)
@given(which=st.integers(0, 4), entry=st.integers(0, 2),
       bad=st.sampled_from([float('nan'), float('inf'), -float('inf')]))
def test_the_pid_refuses_a_non_finite_input_naming_it_and_keeps_its_xi(which, entry, bad):
    pid = scenario('pid').controller()
    pid.step(0.1, np.array([1.0, -1.0, 0.2]), np.zeros(3), (np.zeros(3),) * 3)
    xi = pid.xi.copy()
    inputs = [np.array([1.0, -1.0, 0.2])] + [np.zeros(3) for _ in range(4)]
    inputs[which][entry] = bad
    with pytest.raises(NonFiniteInput, match=f'^{PID_INPUTS[which]} holds a non-finite'):
        pid.step(0.1, inputs[0], inputs[1], tuple(inputs[2:]))
    np.testing.assert_array_equal(pid.xi, xi)


def test_the_pid_takes_finite_inputs_however_large():
    sc = scenario('pid', **{'pid.integral_limit': [0.5, 0.5, 0.5]})
    pid = sc.controller()
    with np.errstate(over='ignore', invalid='ignore'):  # its products overflow, not its check
        pid.step(1.0, np.array([1e308, 1e308, 0.0]), np.zeros(3), (np.zeros(3),) * 3)
    np.testing.assert_array_equal(pid.xi, [0.5, 0.5, 0.0])


finite = st.floats(-1e9, 1e9, allow_nan=False)
vec = st.tuples(finite, finite, finite)


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(sorted(CONTROLLERS)), eta=vec, nu=vec, ref=st.tuples(vec, vec, vec),
       bad=st.sampled_from([None, float('nan'), float('inf')]))
def test_no_controller_ever_commands_a_non_finite_wrench(kind, eta, nu, ref, bad):
    sup = make_supervisor(scenario(kind).controller_params)
    eta = np.array(eta)
    if bad is not None:
        eta[1] = bad
    for _ in range(3):
        tau = sup.step(0.001, eta, np.array(nu), tuple(np.array(r) for r in ref))
        assert np.all(np.isfinite(tau))
