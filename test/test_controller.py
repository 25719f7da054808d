"""The paper's law: regressor, Lyapunov identity, convergence, harmonics, sampling."""

import math

from hypothesis import given, settings, strategies as st
from marine_dp.core import kinematics as kin
from marine_dp.core.errors import ConfigError
from marine_dp.core.controller import (alpha_dot, AdaptiveController, evaluate_law,
                                       fourier_basis, Gains, regressor)
from marine_dp.core.model import VesselParameters
from marine_dp.core.reference import RampedSinusoid
from marine_dp.core.simulation import metrics, run_continuous, SampledLoop, Scenario
import numpy as np
import pytest

from conftest import CONFIG

small = st.floats(-5.0, 5.0, allow_nan=False)
v3 = st.lists(small, min_size=3, max_size=3).map(np.array)


@st.composite
def vessels(draw):
    """Random M (SPD, paper structure) and D (paper structure)."""
    m11, m22, m33 = (draw(st.floats(0.5, 10.0)) for _ in range(3))
    m23 = draw(st.floats(-0.9, 0.9)) * math.sqrt(m22 * m33)
    d = [draw(small) for _ in range(5)]
    M = [m11, 0, 0, 0, m22, m23, 0, m23, m33]
    D = [d[0], 0, 0, 0, d[1], d[2], 0, d[3], d[4]]
    return VesselParameters(M, D)


@settings(max_examples=200)
@given(vessels(), v3, v3, v3)
def test_regressor_times_theta_is_eq_5(vessel, eta_d, eta_d_dot, eta_d_ddot):
    # Eq. (5) transliterated with matrices: M J^T [eta_d_ddot - J_dot J^T eta_d_dot]
    # + D J^T eta_d_dot, with J_dot = J S(psi_d_dot).
    J = kin.rotation(eta_d[2])
    J_dot = J @ kin.skew(eta_d_dot[2])
    rhs = vessel.M @ J.T @ (eta_d_ddot - J_dot @ J.T @ eta_d_dot) + vessel.D @ J.T @ eta_d_dot
    np.testing.assert_allclose(regressor(eta_d, eta_d_dot, eta_d_ddot) @ vessel.theta(), rhs,
                               rtol=1e-10, atol=1e-10)


@settings(max_examples=200)
@given(v3, v3, v3, v3, v3, st.lists(st.floats(0.1, 30.0), min_size=3, max_size=3))
def test_alpha_dot_is_the_time_derivative_of_alpha(eta, nu, eta_d, eta_d_dot, eta_d_ddot, k1):
    # alpha = J^T (eta_d_dot - K1 z1) (eq. 8) = nu - z2 of the law; along eta_dot = J nu
    # (nu held) and a reference of constant eta_d_ddot, its central difference is eq. (15).
    gains = Gains(k1, np.ones(3), np.ones(9), np.ones(3), np.ones(3), 0)
    eta_d[2] = eta[2] + 0.5 * (eta_d[2] / 5.0)  # the yaw error away from the wrap at pi

    def alpha(t):
        pose = eta + t * (kin.rotation(eta[2] + t * nu[2] / 2) @ nu)  # J nu, second order
        pose[2] = eta[2] + t * nu[2]
        ref = (eta_d + t * eta_d_dot + t * t / 2 * eta_d_ddot, eta_d_dot + t * eta_d_ddot,
               eta_d_ddot)
        return nu - evaluate_law(pose, nu, *ref, np.zeros(9), np.zeros((3, 3)), gains).z2
    h = 1e-5
    numeric = (alpha(h) - alpha(-h)) / (2 * h)
    np.testing.assert_allclose(alpha_dot(eta, nu, eta_d, eta_d_dot, eta_d_ddot, k1), numeric,
                               rtol=1e-6, atol=1e-5)


def test_reference_derivatives_are_those_of_eq_48():
    ref = RampedSinusoid([10.0, 10.0, 5.0], 0.2, [0.0, math.pi / 2, 0.0], 0.3)
    h = 1e-5
    for t in (0.0, 0.3, 1.0, 2.5, 17.0):
        eta, d1, d2 = ref(t)
        g = 1 - math.exp(-0.3 * t ** 3)
        np.testing.assert_allclose(
            eta, [10 * math.sin(0.2 * t) * g, 10 * math.cos(0.2 * t) * g,
                  5 * math.sin(0.2 * t) * g], atol=1e-12)
        if t > 0:
            np.testing.assert_allclose(d1, (ref(t + h)[0] - ref(t - h)[0]) / (2 * h), atol=1e-6)
            np.testing.assert_allclose(d2, (ref(t + h)[1] - ref(t - h)[1]) / (2 * h), atol=1e-6)


def structured_disturbance(scenario, W_true, gains):
    """Return a disturbance exactly of the form of eq. (19), with known weights."""
    def d(t, eta, nu):
        z2 = evaluate_law(eta, nu, *scenario.reference(t), np.zeros(9), W_true, gains).z2
        return W_true.T @ fourier_basis(z2, gains.ell)
    return d


def lyapunov_residual(sc, W_true, dt, duration, weight_gain=None):
    """
    Max |dV/dt of (39) - right side of (42)| along an RK4 run, relative to max |(42)|.

    ``weight_gain`` (3 (2h+1), 3): the gain of each Fourier weight in V (psi_j Lambda_i,
    the law's, unless given).
    """
    from marine_dp.core.model import rk4_step
    from marine_dp.core.simulation import continuous_rhs
    gains = sc.controller().gains
    weight_gain = gains.weight_gain if weight_gain is None else weight_gain
    dist = structured_disturbance(sc, W_true, gains)
    rows = W_true.shape[0]
    x = np.concatenate([sc.eta0, sc.nu0, np.zeros(9), np.zeros(rows * 3)])
    theta = sc.params.theta()
    K1, K2, M = np.diag(gains.k1), gains.K2, sc.params.M
    V, Vdot_42 = [], []
    for k in range(int(round(duration / dt)) + 1):
        t = k * dt
        eta, nu, th = x[:3], x[3:6], x[6:15]
        W = x[15:].reshape(rows, 3)
        ref = sc.reference(t)
        law = evaluate_law(eta, nu, *ref, th, W, gains)
        z1, z2 = law.z1, law.z2
        chi = law.Yd @ theta - (sc.params.D @ nu + M @ alpha_dot(eta, nu, *ref, gains.k1))
        Vdot_42.append(-z1 @ K1 @ z1 + z2 @ chi - z2 @ K2 @ z2)
        th_t, W_t = th - theta, W_true - W
        V.append(0.5 * z1 @ z1 + 0.5 * z2 @ M @ z2 + 0.5 * th_t @ (th_t / gains.gamma)
                 + 0.5 * np.sum(W_t * W_t / weight_gain))
        x = rk4_step(continuous_rhs, t, x, dt, sc.params, dist, sc.reference, gains, rows)
    V, Vdot_42 = np.array(V), np.array(Vdot_42)
    # Five-point stencil, O(dt^4) like the RK4 trajectory it differentiates.
    Vdot_num = (-V[4:] + 8 * V[3:-1] - 8 * V[1:-3] + V[:-4]) / (12 * dt)
    scale = np.abs(Vdot_42).max()
    assert scale > 1.0  # a real transient, not a trivially quiet run
    return np.abs(Vdot_num - Vdot_42[2:-2]).max() / scale


@pytest.mark.parametrize('output_gain, dt', [([1.0, 1.0, 1.0], 2e-3), ([2.0, 0.5, 3.0], 1e-3)])
def test_lyapunov_derivative_matches_eq_42(paper, output_gain, dt):
    # Along a run with a disturbance exactly of the form (19), dV/dt of (39) must equal
    # -z1'K1 z1 + z2' chi - z2' K2 z2 of (42), chi = Y_d theta - W theta (34), to the
    # integration accuracy: the residual is small and falls at fourth order with dt.
    # A sign error in any of (24)-(28) leaves a residual of order one.  With an output
    # gain Lambda (the package's extension) V's weight term is sum W~_ji^2 / (psi_j
    # Lambda_i), and (42) holds the same (its faster weights take a finer step).
    sc = Scenario({**paper.sections,
                   'dp_controller': {**paper.controller_params, 'harmonics': 2,
                                     'adaptation.output_gain': output_gain}})
    rows = 3 * (2 * 2 + 1)
    W_true = np.random.default_rng(3).normal(0.0, 0.5, size=(rows, 3))
    coarse = lyapunov_residual(sc, W_true, dt, 2.0)
    fine = lyapunov_residual(sc, W_true, dt / 2, 2.0)
    assert coarse < 1e-4, coarse
    assert fine < coarse / 8.0, (coarse, fine)


def test_lyapunov_check_catches_a_sign_error(paper, monkeypatch):
    # The same check with the sign of (26)-(28) flipped must fail by far.
    import marine_dp.core.controller as ctl
    real = ctl.evaluate_law

    def flipped(*args, **kwargs):
        out = real(*args, **kwargs)
        out.W_rate = -out.W_rate
        return out
    monkeypatch.setattr(ctl, 'evaluate_law', flipped)
    monkeypatch.setattr('marine_dp.core.simulation.evaluate_law', flipped)
    sc = Scenario({**paper.sections,
                   'dp_controller': {**paper.controller_params, 'harmonics': 2}})
    W_true = np.random.default_rng(3).normal(0.0, 0.5, size=(15, 3))
    assert lyapunov_residual(sc, W_true, 2e-3, 2.0) > 1e-2


def test_errors_converge_with_a_disturbance_of_the_assumed_form(paper):
    # Theorem 1: z1, z2 -> 0 when d is exactly of the form (19).
    sc = Scenario({**paper.sections,
                   'dp_controller': {**paper.controller_params, 'harmonics': 1},
                   'trajectory': {**paper.trajectory_params, 'reference.type': 'setpoint'}})
    gains = sc.controller().gains
    W_true = np.random.default_rng(1).normal(0.0, 0.5, size=(9, 3))
    tr = run_continuous(sc, duration=60.0, dt=0.005,
                        disturbance=structured_disturbance(sc, W_true, gains))
    start = np.linalg.norm(tr.z1[0])
    late = tr.t > 55.0
    assert np.linalg.norm(tr.z1[late], axis=1).max() < 1e-3 * start
    assert np.linalg.norm(tr.z2[late], axis=1).max() < 1e-3 * np.abs(tr.z2).max()


def _continuous_l2_and_final_error(h):
    """Run Section 5's continuous law at ``h`` for 50 s; return (L2 of z1, final |z1|)."""
    paper = Scenario.from_file(CONFIG)
    sc = Scenario({**paper.sections, 'dp_controller': {**paper.controller_params, 'harmonics': h}})
    tr = run_continuous(sc, duration=50.0, dt=0.004)
    m = metrics(tr)
    return np.array([m[d]['l2_z1'] for d in ('x', 'y', 'psi')]), np.abs(tr.z1[-1]).max()


def test_paper_scenario_tracks_and_l2_falls_as_h_rises():
    from marine_dp.cli import process_pool
    with process_pool(2) as pool:  # the four runs two at a time (the suite's time)
        runs = dict(zip((0, 1, 3, 5), pool.map(_continuous_l2_and_final_error, (0, 1, 3, 5))))
    l2 = {h: v for h, (v, _) in runs.items()}
    for h, (_, final) in runs.items():
        # The tracking objective is met: the error ends far below its start.
        assert final < 0.05, (h, final)
    for lo, hi in ((0, 1), (1, 3), (3, 5)):
        assert np.all(l2[hi] < l2[lo]), (lo, hi, l2[lo], l2[hi])


def test_sampled_loop_converges_to_the_continuous_law(paper_law):
    # Sampling with zero-order hold is an approximation of the paper's law: the gap in L2
    # of z1 must shrink as the control period does (and is under 1 % at 2 kHz).
    cont = metrics(run_continuous(paper_law, duration=10.0, dt=0.0005))
    gaps = []
    for period in (0.001, 0.0005):
        samp = metrics(SampledLoop(paper_law, control_period=period,
                                   integration_step=period).run(10.0))
        gaps.append(max(abs(samp[d]['l2_z1'] / cont[d]['l2_z1'] - 1) for d in cont))
    assert gaps[1] < gaps[0] / 1.5, gaps
    assert gaps[1] < 0.01, gaps


def test_sampled_options_change_only_what_they_say(paper):
    g = paper.controller().gains
    ref = paper.reference(1.0)
    eta, nu = np.array([1.0, -0.5, 0.2]), np.array([0.1, 0.0, 0.05])
    before = AdaptiveController(g, tau_uses='before_update')
    after = AdaptiveController(g, tau_uses='after_update')
    tau_b = before.step(0.01, eta, nu, ref)
    tau_a = after.step(0.01, eta, nu, ref)
    # Same update, tau differs by exactly the update's contribution.
    np.testing.assert_array_equal(before.theta_hat, after.theta_hat)
    law = before.last
    np.testing.assert_allclose(tau_a - tau_b,
                               law.Yd @ before.theta_hat + before.W.T @ law.phi, atol=1e-12)
    trap = AdaptiveController(g, integration='trapezoidal')
    trap.step(0.01, eta, nu, ref)
    np.testing.assert_allclose(trap.theta_hat, before.theta_hat)  # first step: same rates
    trap.step(0.01, eta, nu + 0.1, ref)
    before.step(0.01, eta, nu + 0.1, ref)
    assert not np.allclose(trap.theta_hat, before.theta_hat)


def test_normalisation_and_leakage_shrink_the_rates(paper):
    g = paper.controller().gains
    ref = paper.reference(2.0)
    eta, nu = np.array([1.0, -0.5, 0.2]), np.array([0.5, 0.1, 0.05])
    th, W = np.ones(9), np.ones((3 * (2 * g.h + 1), 3))
    plain = evaluate_law(eta, nu, *ref, th, W, g)
    norm = evaluate_law(eta, nu, *ref, th, W, g, normalisation=1.0)
    scale = 1 + np.sum(plain.Yd ** 2)
    np.testing.assert_allclose(norm.theta_rate, plain.theta_rate / scale)
    leak = evaluate_law(eta, nu, *ref, th, W, g, theta0=np.zeros(9), leakage=0.5)
    np.testing.assert_allclose(leak.theta_rate, plain.theta_rate - 0.5 * g.gamma * th)


GOOD = dict(k1=[1, 1, 1], k2=[1, 1, 1], gamma=[1] * 9, psi=[1, 1, 1], psi_l=[1, 1, 1],
            harmonics=2)


@pytest.mark.parametrize('change, key, words', [
    ({'k1': [1, -1, 1]}, 'k1', 'positive definite'),
    ({'k2': [1, 2, 0, 2, 1, 0, 0, 0, 1]}, 'k2', 'positive definite'),
    ({'k2': [1, 1]}, 'k2', '3 or 9'),
    ({'gamma': [1] * 8}, 'gamma', '9 entries'),
    ({'psi': [1, float('nan'), 1]}, 'psi', 'finite'),
    ({'psi_l': [1] * 5}, 'psi_l', '3 or 3'),
    ({'harmonics': -1}, 'harmonics', '>= 0'),
    ({'harmonics': 2.5}, 'harmonics', 'integer'),
])
def test_bad_gains_name_the_key(change, key, words):
    with pytest.raises(ConfigError, match=words) as info:
        Gains(**{**GOOD, **change})
    assert info.value.name == key


def test_harmonics_zero_keeps_the_mean_term():
    g = Gains(**{**GOOD, 'harmonics': 0})
    assert g.psi_all.size == 3 and fourier_basis(np.ones(3), g.ell).size == 3


def test_yaw_error_is_wrapped_so_full_turns_do_not_matter(paper):
    g = paper.controller().gains
    ref = paper.reference(3.0)
    eta, nu = np.array([1.0, -0.5, 0.2]), np.array([0.1, 0.0, 0.05])
    a = evaluate_law(eta, nu, *ref, np.zeros(9), np.zeros((33, 3)), g)
    b = evaluate_law(eta + [0.0, 0.0, 4 * math.pi], nu, *ref, np.zeros(9), np.zeros((33, 3)), g)
    np.testing.assert_allclose(a.z1, b.z1, atol=1e-12)
    np.testing.assert_allclose(a.tau_feedback, b.tau_feedback, atol=1e-9)
    assert -math.pi <= a.z1[2] < math.pi


def test_the_sampled_loop_replays_a_realtime_runs_late_wrenches_and_references(paper):
    # What marine_dp_realtime compares a realtime run with: the offline loop where step 5's
    # plant got step 4's wrench (a late wrench, held), step 6's got none yet (zero) and
    # step 8's law ran on step 7's reference carried forward.
    import copy
    from marine_dp.core.reference import extrapolate
    base = SampledLoop(paper)
    out = [base.step() for _ in range(5)]
    before = copy.deepcopy(base.plant)
    replay = SampledLoop(paper, held={5: 4, 6: None}, reference_from={8: 7})
    got = [replay.step() for _ in range(5)]
    for a, b in zip(out, got):  # the same up to the first late step
        np.testing.assert_array_equal(a[4], b[4])
    t5, eta5, nu5, _, tau5 = replay.step()
    np.testing.assert_array_equal(eta5, before.eta)
    before.advance(out[4][4], base.period)  # step 4's wrench over step 5
    np.testing.assert_array_equal(replay.plant.x, before.x)
    assert not np.allclose(tau5, out[4][4])  # step 5's own command was different
    replay.step()
    before.advance(np.zeros(3), base.period)
    np.testing.assert_array_equal(replay.plant.x, before.x)
    replay.step()
    _, _, _, ref8, _ = replay.step()
    p = base.period
    for got_part, want in zip(ref8, extrapolate(paper.reference(7 * p), p)):
        np.testing.assert_array_equal(got_part, want)
    assert not np.allclose(ref8[0], paper.reference(8 * p)[0], rtol=0, atol=1e-15)


def test_the_lyapunov_check_sees_the_output_gain(paper):
    # The output gain in the rates but V with the paper's weights (Lambda forgotten in one
    # of the two) leaves a residual of order one.
    sc = Scenario({**paper.sections,
                   'dp_controller': {**paper.controller_params, 'harmonics': 2,
                                     'adaptation.output_gain': [2.0, 0.5, 3.0]}})
    gains = sc.controller().gains
    W_true = np.random.default_rng(3).normal(0.0, 0.5, size=(15, 3))
    assert lyapunov_residual(sc, W_true, 1e-3, 2.0, gains.psi_full) > 1e-2
