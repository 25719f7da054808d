"""
Our reconstruction of Du et al. (2018), the paper's comparison controller (core/du2018.py).

What is tested is the reconstruction's own derivation, not agreement with the authors' code
(which is not available): the filters give the disturbance model's state exactly, the
disturbance of Section 5 is a linear function of that state, the projection keeps the
estimates in their balls, and the sampled form converges to the continuous one.
"""

from marine_dp.core.du2018 import ORDER
from marine_dp.core.model import rk4_step
from marine_dp.core.simulation import metrics, run_continuous_controller, SampledLoop, Scenario
import numpy as np

from conftest import CONFIG, CONTROLLERS


def scenario(**more):
    return Scenario.from_file(CONFIG, {'dp_controller': {**CONTROLLERS['du2018'], **more}})


def test_the_filters_give_the_disturbance_models_state_and_d_is_linear_in_it():
    sc = scenario()
    c = sc.controller()
    g = c.gains
    M, D = sc.params.M, sc.params.D
    # Any smooth velocity and command: d = tau - M nu_dot - D nu (the paper's model).

    def nu_of(t):
        return np.array([0.3 * np.sin(0.7 * t), 0.2 * np.cos(0.4 * t), 0.1 * np.sin(t)])

    def nu_dot_of(t):
        return np.array([0.21 * np.cos(0.7 * t), -0.08 * np.sin(0.4 * t), 0.1 * np.cos(t)])

    def tau_of(t):
        return np.array([2.0 * np.sin(0.3 * t), 1.5, -np.cos(0.9 * t)])

    def d_of(t):
        return tau_of(t) - M @ nu_dot_of(t) - D @ nu_of(t)
    ref = (np.zeros(3), np.zeros(3), np.zeros(3))
    eta = np.zeros(3)
    n_f = c.filters.size

    def rhs(t, x):
        filters = x[:n_f].reshape(c.filters.shape)
        s = c.evaluate(eta, nu_of(t), ref, filters)
        f_rate = c.rates(s, tau_of(t), c.theta_hat, c.W, filters)[2]
        xi_rate = g.g * x[n_f:] + g.L @ d_of(t)  # the canonical model, driven by the true d
        return np.concatenate([f_rate.ravel(), xi_rate])

    # Filters start at zero; xi(0) = -L M nu(0), the identity's value at t = 0.
    x = np.concatenate([np.zeros(n_f), -g.L @ M @ nu_of(0.0)])
    dt, omega = 0.005, np.concatenate([[1.0], M.ravel(), D.ravel()])
    worst = 0.0
    for k in range(4000):
        x = rk4_step(rhs, k * dt, x, dt)
        t = (k + 1) * dt
        Xi = c.evaluate(eta, nu_of(t), ref, x[:n_f].reshape(c.filters.shape)).phi.reshape(
            3 * ORDER, -1)
        worst = max(worst, np.abs(Xi @ omega - x[n_f:]).max() / np.abs(x[n_f:]).max())
    assert worst < 1e-8  # xi = Xi omega: the observer of the regressor is exact


def test_the_paper_disturbance_is_a_linear_function_of_the_model_state():
    # Section 5's d = sin t per DOF (an exosystem of order 2 <= 4): d_i = theta_i^T xi_i.
    g = scenario().controller().gains
    dt, xi, rows = 0.001, np.zeros(3 * ORDER), []

    def model(t, y):
        return g.g * y + g.L @ (np.sin(t) * np.ones(3))

    for k in range(40000):
        xi = rk4_step(model, k * dt, xi, dt)
        if k * dt >= 20.0:  # after the exp(G t) transient (|G| >= 1.2 1/s)
            rows.append((xi.copy(), np.sin((k + 1) * dt) * np.ones(3)))
    X = np.array([r[0] for r in rows])
    d = np.array([r[1] for r in rows])
    for i in range(3):
        block = X[:, ORDER * i:ORDER * (i + 1)]
        theta, *_ = np.linalg.lstsq(block, d[:, i], rcond=None)
        assert np.abs(block @ theta - d[:, i]).max() < 1e-6


def test_the_projection_keeps_every_estimate_in_its_ball():
    sc = scenario(**{'du2018.alpha_bound': 0.05, 'du2018.kappa_bound': 0.002,
                     'du2018.q_kappa': [0.2, 0.2, 0.2]})
    loop = SampledLoop(sc)
    c = loop.controller
    largest = [0.0, 0.0]
    for _ in range(5000):
        loop.step()
        largest[0] = max(largest[0], np.linalg.norm(c.theta_hat.reshape(3, 6), axis=1).max())
        largest[1] = max(largest[1], np.linalg.norm(c.W, axis=0).max())
    assert 0.05 * 0.99 < largest[0] <= 0.05 * (1 + 1e-12)   # reached, never beyond
    assert 0.002 * 0.99 < largest[1] <= 0.002 * (1 + 1e-12)


def test_the_sampled_form_converges_to_the_continuous_law():
    sc = scenario()
    cont = metrics(run_continuous_controller(sc, duration=5.0))
    errors = []
    for period in (0.004, 0.002, 0.001):
        m = metrics(SampledLoop(sc, period, min(period, 0.001)).run(5.0))
        errors.append(max(abs(m[d]['l2_z1'] / cont[d]['l2_z1'] - 1) for d in m))
    assert errors[2] < 0.01
    assert errors[0] > errors[1] > errors[2]  # first order: the error falls with the period
    print('relative L2 z1 error at 250, 500, 1000 Hz:', errors)
