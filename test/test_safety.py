"""The divergence fix: e-modification, the safety supervisor, the robustness study sample."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from marine_dp.cli import robustness
from marine_dp.core import safety
from marine_dp.core.assembly import safety_limits_from_params
from marine_dp.core.controller import LAW_PRESETS
from marine_dp.core.simulation import Scenario

from conftest import CONFIG


@pytest.fixture
def supervisor(paper):
    """Return the paper's supervised controller (paper.yaml's safety limits)."""
    return paper.supervisor()


def _step(sup, paper, t=3.0, eta=(1.0, -1.0, 1.0), nu=(0.0, 0.0, 0.0), dt=0.01):
    return sup.step(dt, np.array(eta), np.array(nu), paper.reference(t))


def test_implausible_but_finite_estimates_are_reset_and_named(supervisor, paper):
    lim = supervisor.limits
    supervisor.controller.theta_hat[1] = 50.0 * lim.max_parameter_estimate  # finite, absurd
    tau = _step(supervisor, paper)
    assert supervisor.level == safety.ERROR
    assert 'theta_hat[m22]' in supervisor.message and 'reset' in supervisor.message
    np.testing.assert_array_equal(supervisor.controller.theta_hat, supervisor.controller.theta0)
    assert np.all(np.abs(tau) <= lim.max_wrench)
    assert supervisor.counts['implausible'] == 1


@pytest.mark.filterwarnings('error::RuntimeWarning')
@settings(max_examples=60, deadline=None)
@given(big=st.floats(1e100, 1.7976931348623157e308), sign=st.sampled_from([1.0, -1.0]),
       where=st.sampled_from(['eta', 'nu']), row=st.integers(0, 2))
def test_a_finite_state_no_vessel_has_is_refused_and_keeps_the_estimates(big, sign, where,
                                                                         row):
    # A pose or velocity of 1e100 and above (finite, so the decoders pass it): the law's
    # products would overflow to NaN; it is refused before, as NaN is, with no warning.
    paper, sup = _shared()
    _step(sup, paper, t=1.0)  # something learned
    theta, W = sup.controller.theta_hat.copy(), sup.controller.W.copy()
    state = {'eta': [1.0, -1.0, 1.0], 'nu': [0.0, 0.0, 0.0]}
    state[where][row] = sign * big
    before = sup.counts['non_finite']
    tau = sup.step(0.01, np.array(state['eta']), np.array(state['nu']), paper.reference(1.0))
    if where == 'eta' and row == 2:  # a heading wraps: any finite yaw is a heading
        assert np.all(np.isfinite(tau))
        return
    assert not np.any(tau) and sup.counts['non_finite'] == before + 1
    assert sup.message == 'non-finite input refused: zero wrench'
    np.testing.assert_array_equal(sup.controller.theta_hat, theta)
    np.testing.assert_array_equal(sup.controller.W, W)


_SHARED = []


def _shared():
    """Return the paper's scenario and one supervisor, made once (hypothesis's examples)."""
    if not _SHARED:
        paper = Scenario.from_file(CONFIG)
        _SHARED.extend([paper, paper.supervisor()])
    return _SHARED


@pytest.mark.filterwarnings('ignore::RuntimeWarning')  # overflow on purpose
def test_non_finite_estimates_give_zero_and_a_reset(supervisor, paper):
    supervisor.controller.W[0, 0] = math.inf
    tau = _step(supervisor, paper)
    np.testing.assert_array_equal(tau, np.zeros(3))
    assert supervisor.level == safety.ERROR and 'non-finite' in supervisor.message
    assert np.all(supervisor.controller.W == 0.0)


def test_tracking_error_beyond_its_limit_freezes_adaptation_until_half(supervisor, paper):
    lim = supervisor.limits
    far = (paper.reference(3.0)[0] + np.array([2.0 * lim.max_tracking_error[0], 0.0, 0.0]))
    _step(supervisor, paper, eta=far)
    assert supervisor.level == safety.ERROR and 'z1_x' in supervisor.message
    held = supervisor.controller.theta_hat.copy(), supervisor.controller.W.copy()
    _step(supervisor, paper, eta=far)  # frozen: the estimates do not move
    np.testing.assert_array_equal(supervisor.controller.theta_hat, held[0])
    np.testing.assert_array_equal(supervisor.controller.W, held[1])
    near = paper.reference(3.0)[0] + np.array([0.6 * lim.max_tracking_error[0], 0.0, 0.0])
    _step(supervisor, paper, eta=near)  # below the limit, above half: still frozen
    assert supervisor.frozen
    _step(supervisor, paper, eta=paper.reference(3.0)[0] + 0.01)
    assert not supervisor.frozen
    before = supervisor.controller.theta_hat.copy()
    _step(supervisor, paper, eta=paper.reference(3.0)[0] + 0.01)
    assert np.any(supervisor.controller.theta_hat != before)  # adapting again


def test_saturated_wrench_is_clipped_and_holds_the_estimates(paper):
    sc = Scenario.from_file(CONFIG, {'dp_controller': {'safety.max_wrench': [1.0, 1.0, 1.0]}})
    sup = sc.supervisor()
    tau = _step(sup, sc, eta=(3.0, -3.0, 1.5))
    assert np.all(np.abs(tau) <= 1.0) and np.any(np.abs(tau) == 1.0) and sup.saturated
    held = sup.controller.theta_hat.copy()
    _step(sup, sc, eta=(3.0, -3.0, 1.5))  # the last command was clipped: no windup
    np.testing.assert_array_equal(sup.controller.theta_hat, held)


finite_wrench = st.lists(st.floats(-1e300, 1e300), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(ff=finite_wrench, eta=st.lists(st.floats(-50.0, 50.0), min_size=3, max_size=3))
def test_feedforward_comes_off_the_law_before_the_limits(ff, eta):
    # tau = clip(law - feedforward): the law's own command minus the feedforward, within
    # safety.max_wrench, for any finite feedforward (the decoder drops non-finite ones).
    sc = Scenario.from_file(CONFIG)
    with_ff, law = sc.supervisor(), sc.supervisor()
    ref = sc.reference(3.0)
    tau = with_ff.step(0.01, np.array(eta), np.zeros(3), ref, feedforward=np.array(ff))
    plain = law.controller.step(0.01, np.array(eta), np.zeros(3), ref)
    lim = with_ff.limits.max_wrench
    np.testing.assert_array_equal(tau, np.clip(plain - np.array(ff), -lim, lim))
    assert with_ff.saturated == bool(np.any(np.abs(plain - np.array(ff)) > lim))


def test_health_monitor_warns_of_a_growing_error(paper):
    lim = safety_limits_from_params(paper.controller_params)
    mon = safety.HealthMonitor(lim)
    steps = int(round(lim.health_window / 0.01))
    for scale in (0.2, 1.0):  # the second window's largest error is 5x the first's
        for _ in range(steps):
            mon.update(0.01, np.array([scale, 0.0, 0.0]), False, np.zeros(9), np.zeros((3, 3)))
    assert mon.warning and 'tracking error growing' in mon.warning and 'z1_x' in mon.warning
    for _ in range(steps):  # steady: no warning
        mon.update(0.01, np.array([1.0, 0.0, 0.0]), False, np.zeros(9), np.zeros((3, 3)))
    assert mon.warning is None


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@pytest.mark.filterwarnings('ignore::RuntimeWarning')  # overflow on purpose
@settings(max_examples=60, deadline=None)
@given(eta=st.lists(finite_or_not, min_size=3, max_size=3),
       nu=st.lists(finite_or_not, min_size=3, max_size=3),
       theta=st.lists(st.floats(-1e12, 1e12), min_size=9, max_size=9),
       t=st.floats(0.0, 1e4))
def test_supervised_command_is_always_finite_and_within_limits(eta, nu, theta, t):
    sc = Scenario.from_file(CONFIG)
    sup = sc.supervisor()
    sup.controller.theta_hat[:] = theta
    tau = sup.step(0.01, np.array(eta), np.array(nu), sc.reference(t))
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= sup.limits.max_wrench)


def test_e_modification_is_off_in_the_paper_law_and_on_by_default(paper):
    assert paper.controller().e_modification == 0.1
    sc = Scenario.from_file(CONFIG, {'dp_controller': LAW_PRESETS['paper']})
    assert sc.controller().e_modification == 0.0


def test_perturbed_start_diverges_with_the_paper_law_not_with_the_default():
    # The case: 100 Hz, the reference 1 s ahead of the vessel.  The unmodified law
    # first converges, then its Fourier weights' gain drifts until the sampled loop is
    # unstable; the health monitor warns before the error blows up.
    case = {'config': CONFIG, 'start': 'shift 1 s', 'reference': 'eq48', 'rate_hz': 100.0,
            'horizon': 120.0, 'final_window': 30.0}
    paper = robustness.run_case({**case, 'law': 'paper'})
    default = robustness.run_case({**case, 'law': 'default'})
    assert not paper['stable']
    assert paper['first_warning_s'] is not None
    assert paper['first_warning_s'] < paper['diverged_at_s']
    assert default['stable'] and default['final_max_abs_z1'] < 0.01


@pytest.mark.parametrize('rate, start, reference', [
    (50.0, 'offset 5 m, -5 m, 2 rad', 'setpoint'),
    (50.0, 'plant M x2', 'eq48-deg'),
    (100.0, 'offset -10 m, 10 m, -3 rad', 'eq48'),
    (100.0, 'plant M x2', 'eq48'),
    (200.0, 'shift 2 s', 'eq48'),
])
def test_robustness_study_sample(rate, start, reference):
    # A sample of the study (docs/robustness.md, Robustness) with the default law: bounded, small.
    row = robustness.run_case({'config': CONFIG, 'law': 'default', 'start': start,
                               'reference': reference, 'rate_hz': rate, 'horizon': 120.0,
                               'final_window': 30.0})
    assert row['stable'], row
    assert row['final_max_abs_z1'] < 0.05, row
